"""Our datasets <-> Deng et al.'s All_{n}.pkl, both ways, and the two CLI commands."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from harness.camera import Camera
from harness.cli import main
from harness.compat.softgym.conversions import depth_to_uint8
from harness.compat.softgym.deng_dataset import export_deng, import_deng, write_deng_pickle
from harness.data import DatasetWriter, DemoDataset, DemoEpisode, DemoStep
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


@pytest.mark.parametrize("with_done", [False, True])
def test_round_trip_through_all_pkl(tmp_path, with_done) -> None:
    ours = synthetic_dataset(tmp_path / "ours")
    exported = export_deng(ours, with_done=with_done)
    training = [s for _, _, s in ours.steps()]
    n = len(training)
    multi = sum(1 for e in ours.episodes() for s in e.steps[:2] if s.training) // 2
    assert len(exported["instruction"]) == (n + (n - multi if with_done else 0))
    path = write_deng_pickle(exported, tmp_path / "All_2.pkl")
    with open(path, "rb") as handle:
        loaded = pickle.load(handle)
    assert_same_pickles(loaded, exported)
    assert b"numpy._core" not in path.read_bytes()  # loadable by NumPy 1 (Python 3.6)
    back = DemoDataset(import_deng(path, tmp_path / "back", camera=Camera(width=W, height=H)))
    # the fields the format holds are identical: frames (depth at its 1/255 m), pixels,
    # instructions; and exporting again gives the same file
    got = [s for _, _, s in back.steps()]
    assert len(got) == n
    for a, b in zip(training, got, strict=True):
        assert np.array_equal(a.rgb, b.rgb) and a.instruction == b.instruction
        assert np.array_equal(depth_to_uint8(a.depth), depth_to_uint8(b.depth))
        assert np.array_equal(a.pick_px, b.pick_px) and np.array_equal(a.place_px, b.place_px)
        assert np.array_equal(b.mask, a.depth < 1.0)
    assert_same_pickles(export_deng(back, with_done=with_done), exported)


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
    bad = tmp_path / "bad.pkl"
    bad.write_bytes(pickle.dumps({"depth": []}))
    assert main(["import-softgym", "--pkl", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "lacks key 'pick'" in capsys.readouterr().err
