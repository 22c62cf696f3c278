"""One writer per --out and per dataset."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from harness.data import DemoDataset
from harness.util.locks import LockHeld, exclusive_lock


def test_second_eval_into_a_busy_out_is_refused_naming_the_holder(tmp_path, shared_cache,
                                                                  plugin_env):
    out = tmp_path / "busy"
    args = [sys.executable, "-m", "harness.cli", "eval", "--method", "misbehaving",
            "--method-config", '{"modes": ["slow"]}', "--task", "corner", "--split", "ut",
            "--episodes", "1", "--preset", "tiny", "--out", str(out), "--cache",
            str(shared_cache), "--no-progress"]
    first = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             env=plugin_env, start_new_session=True)
    try:
        lock = out / ".lock"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and first.poll() is None:
            if lock.exists() and lock.read_text().strip() == str(first.pid):
                break
            time.sleep(0.05)
        assert first.poll() is None, "the first run should still hold the lock"
        second = subprocess.run(args, capture_output=True, text=True, env=plugin_env)
        assert first.poll() is None  # the first one sleeps 60 s in its first step
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()
    assert second.returncode == 2
    assert second.stderr.strip() == (
        f"harness: error: {out} is in use by another harness process (pid {first.pid}); "
        "wait for it to finish or choose another --out")
    assert not (out / "records.jsonl").exists()


def test_a_killed_holder_does_not_block(tmp_path):
    path = tmp_path / "out" / ".lock"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from pathlib import Path\n"
        "from harness.util.locks import exclusive_lock\n"
        f"with exclusive_lock(Path({str(path)!r}), 'x'):\n"
        "    print('held', flush=True); time.sleep(60)")], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(LockHeld, match=f"pid {holder.pid}"), exclusive_lock(path, "x"):
        pass
    holder.kill()
    holder.wait()
    with exclusive_lock(path, "x"), exclusive_lock(path, "x"):  # free, and re-entrant
        assert path.read_text().strip() == str(os.getpid())


def test_two_demos_sharing_a_cache_both_get_the_dataset(tmp_path, shared_cache):
    """The loser waits for the winner's dataset and reuses it, with no FileExistsError."""
    cache = tmp_path / "cache"
    cache.mkdir()
    (shared_cache / "states").mkdir(exist_ok=True)
    (cache / "states").symlink_to(shared_cache / "states")  # settled cloths, not datasets
    args = [sys.executable, "-m", "harness.cli", "demos", "--task", "corner", "--episodes",
            "1", "--preset", "tiny", "--cache", str(cache), "--no-progress", "--workers", "1"]
    runs = [subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for _ in range(2)]
    outcomes = [(run.wait(), *run.communicate()) for run in runs]
    assert [rc for rc, _, _ in outcomes] == [0, 0], outcomes
    assert outcomes[0][1] == outcomes[1][1]  # the same "dataset: PATH" line
    path = outcomes[0][1].strip().removeprefix("dataset: ")
    DemoDataset(path).validate()
    assert [p.name for p in (cache / "datasets").iterdir() if not p.name.endswith(".lock")] == [
        os.path.basename(path)]
