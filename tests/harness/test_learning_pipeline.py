"""The learning foundation end to end: a tiny torch heatmap method (a test plugin) trains
on all five tasks through baselines.common, resumes a killed training, loads once, acts
batched, and evaluates to the same bits with one or two workers (tiny preset).

The commands run in this process (`harness.cli.main`, the benchmark's `main`), with the
plugin installed on sys.path (the `plugins` fixture), except the training that is killed:
a SIGKILL needs a process of its own."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from harness.cli import main
from tasks import list_tasks

pytest.importorskip("torch")

REPO = Path(__file__).resolve().parents[2]


def _called(entry, argv: list[str]) -> SimpleNamespace:
    """`entry(argv)` in this process: its exit status (an argparse error's SystemExit
    included) and what it printed, as a fresh interpreter would have exited and printed."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = entry(argv)
        except SystemExit as exit_:
            code = exit_.code
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def _run(out, cache, workers: int) -> SimpleNamespace:
    return _called(main, ["run", "--method", "tiny_heatmap", "--task", "all", "--preset",
                          "tiny", "--episodes", "1", "--demos", "1", "--split", "si",
                          "--device", "cpu", "--out", str(out), "--cache", str(cache),
                          "--no-progress", "--workers", str(workers)])


@pytest.mark.slow
def test_run_all_trains_once_and_evaluates_the_same_with_any_workers(tmp_path, shared_cache,
                                                                     plugins):
    one = _run(tmp_path / "w1", shared_cache, 1)
    assert one.returncode == 0, one.stderr
    two = _run(tmp_path / "w2", shared_cache, 2)
    assert two.returncode == 0, two.stderr
    rows = [line for line in one.stdout.splitlines() if line.startswith("| tiny_heatmap |")]
    assert [row.split("|")[2].strip() for row in rows] == list_tasks()
    # one checkpoint for all five tasks, trained through the shared trainer
    ckpt = tmp_path / "w1" / "checkpoint"
    assert (ckpt / "checkpoints" / "last" / "model.safetensors").exists()
    assert (ckpt / "log.csv").read_text().count("\n") >= 3
    assert (ckpt / "policy" / "model.safetensors").read_bytes() == (
        tmp_path / "w2" / "checkpoint" / "policy" / "model.safetensors").read_bytes()
    for task in list_tasks():
        a = json.loads((tmp_path / "w1" / task / "summary.json").read_text())
        b = json.loads((tmp_path / "w2" / task / "summary.json").read_text())
        assert a["splits"] == b["splits"], task
        assert a["splits"]["si"]["steps"] > 0
        assert _records(tmp_path / "w1" / task) == _records(tmp_path / "w2" / task)
    _check_heldout_accuracy(ckpt)


def _check_heldout_accuracy(checkpoint) -> None:
    """benchmarks/heldout_accuracy.py measures the checkpoint on its own validation
    episodes: one row per held-out task, then the row of all of them."""
    from harness.data import DemoDataset

    done = _heldout_accuracy(checkpoint)
    assert done.returncode == 0, done.stderr
    training = json.loads((checkpoint / "training.json").read_text())
    assert training["method_preset"] == "tiny"  # no --method-preset: the default, named
    dataset = DemoDataset(training["dataset"])
    held = _trainer_split(dataset, training, "val")  # the trainer's validation split
    steps = len(held)
    rows = {line.split("|")[1].strip(): line.split("|")[2].strip()
            for line in done.stdout.splitlines() if line.startswith("| ") and "---" not in line}
    assert rows.pop("task") == "steps"
    assert rows.pop("all") == str(steps) and steps > 0
    assert set(rows) == {dataset.episode(e).task for _, e, _ in held}
    # --split train: the trained-on episodes, spread over the tasks (the first and the last)
    done = _heldout_accuracy(checkpoint, "--split", "train", "--max-episodes", "2")
    assert done.returncode == 0, done.stderr
    trained = _trainer_split(dataset, training, "train")
    episodes = sorted({e for _, e, _ in trained})
    chosen = {episodes[0], episodes[-1]}
    assert "2 trained-on episodes" in done.stdout
    all_row = next(line for line in done.stdout.splitlines() if line.startswith("| all |"))
    assert all_row.split("|")[2].strip() == str(sum(e in chosen for _, e, _ in trained))
    bad = _heldout_accuracy(checkpoint, "--max-episodes", "0")
    assert bad.returncode == 2 and "--max-episodes must be at least 1" in bad.stderr


def _heldout_accuracy(checkpoint, *args: str) -> SimpleNamespace:
    """benchmarks/heldout_accuracy.py's `main`, which its `__main__` block exits with."""
    spec = importlib.util.spec_from_file_location(
        "heldout_accuracy", REPO / "benchmarks" / "heldout_accuracy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return _called(module.main, [str(checkpoint), *args])


def _trainer_split(dataset, training: dict, split: str) -> list:
    """The (dataset, episode, step) samples of the trainer's `split`, as it drew them."""
    from baselines.common.data import DemoTorchDataset

    return DemoTorchDataset(dataset, context_frames=0, split=split,
                            val_fraction=training["config"]["val_fraction"],
                            seed=training["seed"]).samples


def _records(out) -> list[dict]:
    """The records without their run digest (which hashes the checkpoint's path) and so
    without their own digest, which covers it."""
    records = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    return sorted(({k: v for k, v in r.items() if k not in ("run", "digest")} for r in records),
                  key=lambda r: (r["split"], r["episode"]))


def _train(out, cache, epochs: int) -> list[str]:
    return ["train", "--method", "tiny_heatmap", "--task", "all", "--episodes", "1",
            "--preset", "tiny", "--device", "cpu", "--method-config",
            json.dumps({"epochs": epochs}), "--out", str(out), "--cache", str(cache),
            "--no-progress"]


@pytest.mark.slow
def test_a_killed_training_resumes_to_the_same_weights(tmp_path, shared_cache, plugin_env,
                                                       plugins):
    epochs = 30
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "harness.cli",
                             *_train(killed, shared_cache, epochs)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=plugin_env, start_new_session=True)
    last = killed / "checkpoints" / "last" / "state.json"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None and not last.exists():
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert last.exists(), "the training should have saved an epoch before the kill"
    assert not (killed / "training.json").exists(), "killed before it finished"
    resumed = _called(main, _train(killed, shared_cache, epochs))
    assert resumed.returncode == 0, resumed.stderr
    fresh = tmp_path / "fresh"
    straight = _called(main, _train(fresh, shared_cache, epochs))
    assert straight.returncode == 0, straight.stderr
    assert (killed / "policy" / "model.safetensors").read_bytes() == (
        fresh / "policy" / "model.safetensors").read_bytes()
    assert json.loads((killed / "checkpoints" / "last" / "state.json").read_text())[
        "epoch"] == epochs
