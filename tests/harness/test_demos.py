"""Demonstrations: real oracle rollouts on disk, byte-identical for the same seed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main
from harness.data import DatasetError, DemoDataset
from harness.demos import DemoConfig, generate_demos
from tasks import get_task


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_demo_dataset_is_deterministic_and_readable(tmp_path, shared_cache):
    config = dict(task="tshirt", episodes=2, seed=0, sim_preset="tiny", cache_dir=shared_cache,
                  progress=False, workers=2)
    first = generate_demos(DemoConfig(**config, out=tmp_path / "a"))
    second = generate_demos(DemoConfig(**config, out=tmp_path / "b"))
    assert _files(first) == _files(second)

    data = DemoDataset(first)
    assert len(data) == 2
    unseen = set(get_task("tshirt").unseen_subtasks)
    for _, _, step in data.steps():
        assert step.subtask not in unseen
        assert step.rgb.shape == (224, 224, 3) and step.mask.any()
        # the picked pixel lies on the cloth the step saw (oracle picks keypoints), within
        # 2 px (7 mm from 1.0 m): a garment's corner vertex can sit on the outline's edge
        u, v = np.floor(step.pick_px).astype(int)
        assert step.mask[max(v - 2, 0):v + 3, max(u - 2, 0):u + 3].any()
        assert not np.allclose(step.positions_before, step.positions_after)
        assert step.arms == ("right",)  # the oracle acts with Action.single's arm


def test_every_step_is_stored_and_untaught_episodes_count(tmp_path, shared_cache, capsys):
    """Format 3: the held-out (oracle-performed) steps and the final frame are kept, and
    a demonstration with no training step (triangle seed 1) is stored, with no note."""
    path = generate_demos(DemoConfig(task="triangle", episodes=2, sim_preset="tiny",
                                     cache_dir=shared_cache, out=tmp_path / "d",
                                     progress=False))
    assert "note" not in capsys.readouterr().err
    data = DemoDataset(path)
    plans = [get_task("triangle").plan("train", s) for s in (0, 1)]
    assert len(data) == 2 and data.untaught_episodes == 1
    assert data.episode_steps == tuple(len(p.steps) for p in plans)
    assert data.training_steps == tuple(
        (e, s.index) for e, p in enumerate(plans) for s in p.steps if s.method_acts)
    for episode, plan in zip(data.episodes(), plans, strict=True):
        assert episode.seed == plan.seed
        assert [s.index for s in episode.steps] == [s.index for s in plan.steps]
        assert [s.training for s in episode.steps] == [s.method_acts for s in plan.steps]
        assert episode.instructions == [s.instruction for s in plan.steps]
        np.testing.assert_array_equal(episode.steps[0].positions_after,
                                      episode.steps[1].positions_before)
        assert episode.final_mask.any() and not np.array_equal(
            episode.final_depth, episode.steps[-1].depth)
    assert list(data.steps()) != [] and len(list(data.steps(include_non_training=True))) == 4


def test_cached_dataset_with_other_parameters_is_refused(tmp_path, shared_cache):
    out = tmp_path / "demos"
    generate_demos(DemoConfig(task="corner", episodes=1, sim_preset="tiny",
                              cache_dir=shared_cache, out=out, progress=False))
    with pytest.raises(DatasetError, match="episodes"):
        generate_demos(DemoConfig(task="corner", episodes=2, sim_preset="tiny",
                                  cache_dir=shared_cache, out=out, progress=False))


@pytest.mark.slow
def test_killed_demos_leave_no_partial_directory_behind(tmp_path, shared_cache):
    """The partial directory of a killed `harness demos` is removed by the next writer."""
    out = tmp_path / "demos"
    args = [sys.executable, "-m", "harness.cli", "demos", "--task", "corner", "--episodes", "2",
            "--preset", "tiny", "--out", str(out), "--cache", str(shared_cache),
            "--no-progress", "--workers", "1"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        # a writer holds its partial directory from the moment its lock file exists
        if any(p.name.startswith(".demos.partial-") and (p / ".writer.lock").exists()
               for p in tmp_path.iterdir()):
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert [p.name for p in tmp_path.iterdir() if ".partial-" in p.name], "killed too late"
    assert not out.exists()

    generate_demos(DemoConfig(task="corner", episodes=2, sim_preset="tiny",
                              cache_dir=shared_cache, out=out, progress=False))
    assert sorted(p.name for p in tmp_path.iterdir()) == [".demos.lock", "demos"]
    DemoDataset(out).validate()


def test_cached_dataset_with_a_deleted_chunk_is_refused(tmp_path, shared_cache, capsys):
    """A cached dataset with a deleted chunk is refused in one line, not read as zeros."""
    cache = tmp_path / "cache"
    cache.mkdir()
    (shared_cache / "states").mkdir(exist_ok=True)
    (cache / "states").symlink_to(shared_cache / "states")
    argv = ["demos", "--task", "corner", "--episodes", "1", "--preset", "tiny", "--cache",
            str(cache), "--no-progress"]
    assert main(argv) == 0
    path = Path(capsys.readouterr().out.strip().removeprefix("dataset: "))
    chunk = sorted(p for p in (path / "episodes" / "000000" / "rgb").rglob("*")
                   if p.is_file() and p.name != "zarr.json")[0]
    chunk.unlink()
    with pytest.raises(DatasetError, match="is missing"):
        DemoDataset(path).validate()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"harness: error: {path} is corrupt: {chunk.relative_to(path).as_posix()} "
                   "is missing (the manifest lists it); delete it to regenerate it")


class _Counting:
    """The local executor, counting the rollouts it is asked for; with `stop_after`, a
    KeyboardInterrupt once that many have finished (a user's Ctrl-C mid-run)."""

    def __init__(self, stop_after: int | None = None) -> None:
        from harness.executors.local import LocalExecutor

        self.inner, self.stop_after, self.asked = LocalExecutor(), stop_after, 0

    def rollouts(self, specs, workers):
        self.asked += len(specs)
        for done, item in enumerate(self.inner.rollouts(specs, workers), start=1):
            yield item
            if done == self.stop_after:
                raise KeyboardInterrupt


def test_an_interrupted_run_keeps_its_rollouts_and_resumes_to_the_same_bytes(
        tmp_path, monkeypatch):
    import harness.demos as demos

    cache = tmp_path / "cache"
    config = dict(task="corner", episodes=2, seed=0, sim_preset="tiny", cache_dir=cache,
                  progress=False, workers=1)
    whole = generate_demos(DemoConfig(**config, out=tmp_path / "whole"))
    assert not (cache / "demo-rollouts").exists() or not any(
        (cache / "demo-rollouts").iterdir()), "the store outlived its dataset"

    interrupted = _Counting(stop_after=1)
    monkeypatch.setattr(demos, "get_executor", lambda *a: interrupted)
    with pytest.raises(KeyboardInterrupt):
        generate_demos(DemoConfig(**config, out=tmp_path / "resumed"))
    assert not (tmp_path / "resumed").exists()
    kept = list((cache / "demo-rollouts").rglob("*.pkl"))
    assert len(kept) == 1

    resumed = _Counting()
    monkeypatch.setattr(demos, "get_executor", lambda *a: resumed)
    path = generate_demos(DemoConfig(**config, out=tmp_path / "resumed"))
    assert resumed.asked == 1  # only the rollout the first run had not finished
    assert _files(path) == _files(whole)
    assert not list((cache / "demo-rollouts").rglob("*.pkl"))


def test_a_damaged_stored_rollout_is_dropped_not_trusted(tmp_path):
    from harness.protocol.finished_rollouts import FinishedRollouts

    store = FinishedRollouts(tmp_path / "store")
    store.directory.mkdir()
    (store.directory / "000000.pkl").write_bytes(b"half a pickle")
    assert store.load(1) == {}
    assert not (store.directory / "000000.pkl").exists()
