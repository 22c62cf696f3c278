"""Our datasets <-> Deng et al.'s All_{n}.pkl, both ways, and the two CLI commands."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from harness.camera import Camera
from harness.cli import main
from harness.compat.softgym.conversions import depth_to_uint8, flex_depth
from harness.compat.softgym.deng_dataset import export_deng, import_deng, write_deng_pickle
from harness.data import DatasetWriter, DemoDataset, DemoEpisode, DemoStep
from harness.util.safe_pickle import load as safe_load
from tasks import get_task

H = W = 32


def _frame(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = np.ones((H, W), np.float32)
    depth[8:24, 8:24] = rng.uniform(0.97, 0.995, (16, 16)).astype(np.float32)
    return rgb, depth, depth < 1.0


def synthetic_dataset(path, seeds=(0, 1)) -> DemoDataset:
    """Half-task episodes (two multi steps, then a single) with their plans' instructions
    and training flags, and random frames: no simulation needed for a format test."""
    rng = np.random.default_rng(0)
    camera = Camera(width=W, height=H)
    with DatasetWriter(path, {"test": True}, {}) as writer:
        for seed in seeds:
            plan = get_task("half").plan("train", seed)
            steps = []
            for s in plan.steps:
                rgb, depth, mask = _frame(rng)
                pick, place = rng.uniform(0, W, 2), rng.uniform(0, W, 2)
                steps.append(DemoStep.one_arm(
                    "right", pick, place, np.zeros(3) + 0.1, np.zeros(3) + 0.2,
                    instruction=s.instruction, subtask=s.subtask, index=s.index,
                    training=s.method_acts, rgb=rgb, depth=depth, mask=mask,
                    positions_before=np.zeros((4, 3)), positions_after=np.ones((4, 3))))
            rgb, depth, mask = _frame(rng)
            writer.add_episode(DemoEpisode(
                task="half", subtask=plan.subtask, split="train", seed=seed,
                camera=camera.to_dict(), steps=tuple(steps), final_rgb=rgb,
                final_depth=depth, final_mask=mask))
    return DemoDataset(path)


def assert_same_pickles(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for key in a:
        assert len(a[key]) == len(b[key]), key
        for x, y in zip(a[key], b[key], strict=True):
            assert np.array_equal(np.asarray(x), np.asarray(y)), key


@pytest.mark.parametrize("task", ["softgym", "half"])
@pytest.mark.parametrize("with_done", [False, True])
def test_round_trip_through_all_pkl(tmp_path, with_done, task) -> None:
    """Export, import (under the default task name or `--task half`, which has a plan of
    its own) and export again: the same file, multi pairs and done samples included."""
    ours = synthetic_dataset(tmp_path / "ours")
    exported = export_deng(ours, with_done=with_done)
    training = [s for _, _, s in ours.steps()]
    n = len(training)
    multi = sum(1 for e in ours.episodes() for s in e.steps[:2] if s.training) // 2
    assert len(exported["instruction"]) == (n + (n - multi if with_done else 0))
    path = write_deng_pickle(exported, tmp_path / "All_2.pkl")
    assert_same_pickles(safe_load(path), exported)  # the restricted unpickler reads ours
    assert b"numpy._core" not in path.read_bytes()  # loadable by NumPy 1 (Python 3.6)
    back = DemoDataset(import_deng(path, tmp_path / "back", camera=Camera(width=W, height=H),
                                   task=task))
    # the fields the format holds are identical: frames (depth at its 1/255 m), pixels,
    # instructions; and exporting again gives the same file
    got = [s for _, _, s in back.steps()]
    assert len(got) == n
    for a, b in zip(training, got, strict=True):
        assert np.array_equal(a.rgb, b.rgb) and a.instruction == b.instruction
        # out in FleX's units (the cloth at their resting height), back in as written
        assert np.array_equal(depth_to_uint8(flex_depth(a.depth, a.mask, 1.0)),
                              depth_to_uint8(b.depth))
        assert np.array_equal(a.pick_px, b.pick_px) and np.array_equal(a.place_px, b.place_px)
        assert np.array_equal(b.mask, a.depth < 1.0)
    assert_same_pickles(export_deng(back, with_done=with_done), exported)


def _episode_shapes(dataset: DemoDataset) -> list[list[str]]:
    """Each episode's step instructions, in dataset order."""
    return [[s.instruction for s in e.steps] for e in dataset.episodes()]


def test_done_samples_give_the_episodes_back(tmp_path) -> None:
    """A done sample closes a step group, not an episode; the import joins the groups whose
    frames follow on. Half seed 1's three steps come back as one episode, and seed 0's
    held-out last step (not in the file) ends its episode after the multi pair."""
    ours = synthetic_dataset(tmp_path / "ours")
    path = write_deng_pickle(export_deng(ours, with_done=True), tmp_path / "All_2.pkl")
    back = DemoDataset(import_deng(path, tmp_path / "back", camera=Camera(width=W, height=H)))
    first, second = ours.episodes()
    assert _episode_shapes(back) == [[s.instruction for s in first.steps[:2]],
                                     [s.instruction for s in second.steps]]
    episodes = list(back.episodes())
    assert [e.cloth["primitives"] for e in episodes] == [["multi"] * 2,
                                                         ["multi"] * 2 + ["single"]]
    assert all(e.cloth["final_frame_known"] for e in episodes)
    assert np.array_equal(episodes[0].final_rgb, first.steps[2].rgb)  # what the pair left
    assert np.array_equal(episodes[1].final_rgb, second.final_rgb)
    # without done samples the file says nothing of episodes: one sample, one episode
    plain = write_deng_pickle(export_deng(ours), tmp_path / "plain.pkl")
    assert [len(e) for e in _episode_shapes(DemoDataset(import_deng(
        plain, tmp_path / "plain", camera=Camera(width=W, height=H))))] == [1] * 5


@pytest.mark.slow
def test_a_real_two_episode_dataset_comes_back_as_two_episodes(tmp_path) -> None:
    """`harness demos` on the tiny cloth, exported and imported with --with-done: the
    episodes, their steps, frames and final frames as they were (in FleX's depth)."""
    from harness.demos import DemoConfig, generate_demos

    demos = tmp_path / "demos"
    generate_demos(DemoConfig(task="half", episodes=2, seed=1, sim_preset="tiny",
                              cache_dir=tmp_path / "cache", progress=False, workers=2,
                              out=demos))
    pkl = tmp_path / "All_2.pkl"
    assert main(["export-softgym", "--dataset", str(demos), "--out", str(pkl),
                 "--with-done"]) == 0
    assert main(["import-softgym", "--pkl", str(pkl), "--out", str(tmp_path / "back"),
                 "--task", "half"]) == 0
    ours, back = DemoDataset(demos), DemoDataset(tmp_path / "back")
    assert len(ours) == len(back) == 2
    assert _episode_shapes(back) == _episode_shapes(ours)
    for a, b in zip(ours.episodes(), back.episodes(), strict=True):
        assert [s.training for s in a.steps] == [True] * 3  # seeds 1, 2: no held-out step
        for x, y in zip(a.steps, b.steps, strict=True):
            assert np.array_equal(x.rgb, y.rgb) and np.array_equal(x.pick_px, y.pick_px)
        assert np.array_equal(a.final_rgb, b.final_rgb)
        assert np.array_equal(depth_to_uint8(flex_depth(a.final_depth, a.final_mask, 1.0)),
                              depth_to_uint8(b.final_depth))
    again = tmp_path / "again.pkl"
    assert main(["export-softgym", "--dataset", str(tmp_path / "back"), "--out", str(again),
                 "--with-done"]) == 0
    assert_same_pickles(safe_load(again), safe_load(pkl))


def test_cli_export_and_import(tmp_path, capsys) -> None:
    synthetic_dataset(tmp_path / "ours", seeds=(0,))
    pkl = tmp_path / "All_1.pkl"
    assert main(["export-softgym", "--dataset", str(tmp_path / "ours"), "--out", str(pkl),
                 "--with-done", "--no-rgb"]) == 0
    with open(pkl, "rb") as handle:
        data = pickle.load(handle)
    assert "rgbs" not in data and 1 in data["success"]
    assert main(["import-softgym", "--pkl", str(pkl), "--out", str(tmp_path / "back"),
                 "--task", "half"]) == 0
    assert DemoDataset(tmp_path / "back").episode(0).task == "half"
    # the README's own flags, back out: the same samples, no done sample inside a multi pair
    again = tmp_path / "again.pkl"
    assert main(["export-softgym", "--dataset", str(tmp_path / "back"), "--out", str(again),
                 "--with-done", "--no-rgb"]) == 0
    with open(again, "rb") as handle:
        assert_same_pickles(pickle.load(handle), data)
    bad = tmp_path / "bad.pkl"
    bad.write_bytes(pickle.dumps({"depth": []}))
    assert main(["import-softgym", "--pkl", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "lacks key 'pick'" in capsys.readouterr().err


class _Touch:
    """Unpickling this runs `touch path`: what a crafted All_{n}.pkl can do to plain pickle."""

    def __init__(self, path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return os.system, (f"touch {self.path}",)


def _import_softgym(pkl, out) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", "import-softgym", "--pkl",
                           str(pkl), "--out", str(out)], capture_output=True, text=True,
                          timeout=120, check=False)


def test_cli_refuses_a_crafted_pickle_before_it_runs(tmp_path) -> None:
    marker = tmp_path / "pwned"
    pkl = tmp_path / "All_1.pkl"
    payload = {"depth": [_Touch(marker)], "pick": [], "place": [], "instruction": []}
    pkl.write_bytes(pickle.dumps(payload, protocol=4))
    done = _import_softgym(pkl, tmp_path / "out")
    assert (done.returncode, done.stdout) == (2, "")
    system = f"{os.system.__module__}.system"  # posix.system on Linux and macOS
    assert done.stderr == (f"harness: error: {pkl}: refused to load pickle: it asks for "
                           f"{system}, which a Deng/SoftGym dataset never holds (allowed: "
                           "numpy arrays, dtypes and built-in containers)\n")
    assert not marker.exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("content, reason", [
    pytest.param(b"depth,pick,place\n1,2,3\n",
                 "(it starts with b'depth,pick,place', not a pickle's header)", id="text"),
    pytest.param(b"", "(the file is empty)", id="empty"),
    pytest.param(pickle.dumps({"depth": [np.zeros((4, 4), np.uint8)]}, protocol=4)[:40],
                 "(pickle data was truncated)", id="truncated"),
])
def test_cli_says_one_line_for_a_file_that_is_no_pickle(tmp_path, content, reason) -> None:
    pkl = tmp_path / "All_1.pkl"
    pkl.write_bytes(content)
    done = _import_softgym(pkl, tmp_path / "out")
    assert (done.returncode, done.stdout) == (2, "")
    assert done.stderr.startswith(f"harness: error: {pkl}: not a readable pickle ")
    assert done.stderr.endswith(f"{reason}; expected a Deng/SoftGym dataset\n")
    assert done.stderr.count("\n") == 1 and not (tmp_path / "out").exists()


@pytest.mark.parametrize("change, message", [
    ({"depth": [np.zeros(4)]}, "sample 0: depth is a float64 array of shape (4,); valid: an "
                               "H x W uint8 array"),
    ({"pick": ["corner"]}, "sample 0: pick is a str; valid: a pixel (u, v)"),
    ({"instruction": [3]}, "sample 0: instruction is an int; valid: a str"),
    ({"rgbs": [np.zeros((4, 4), np.uint8)]}, "sample 0: rgbs is a uint8 array of shape (4, 4); "
                                             "valid: a uint8 array of shape (4, 4, 3) (the "
                                             "depth's, by 3)"),
    ({"success": 0}, "'success' is an int; valid: a list"),
])
def test_cli_says_one_line_for_a_pickle_of_the_wrong_content(tmp_path, capsys, change,
                                                            message) -> None:
    data = {"depth": [np.zeros((4, 4), np.uint8)], "pick": [np.zeros(2)],
            "place": [np.ones(2)], "instruction": ["Fold it."], **change}
    pkl = tmp_path / "All_1.pkl"
    pkl.write_bytes(pickle.dumps(data, protocol=4))
    assert main(["import-softgym", "--pkl", str(pkl), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"harness: error: {pkl}: {message}\n"
    assert not (tmp_path / "out").exists()
