"""A method's exception is its own failure, recorded, never the run's end."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def _eval(out, cache, env, *extra: str) -> subprocess.CompletedProcess:
    modes = ["raise_runtime", "raise_value"]  # episode seed e raises modes[e] at step 0
    return subprocess.run(
        [sys.executable, "-m", "harness.cli", "eval", "--method", "misbehaving",
         "--method-config", json.dumps({"modes": modes}), "--task", "triangle", "--split",
         "si", "--episodes", "2", "--preset", "tiny", "--out", str(out), "--cache", str(cache),
         "--no-progress", "--workers", "1", *extra], capture_output=True, text=True, env=env)


def test_method_errors_are_recorded_and_the_run_goes_on(tmp_path, shared_cache, plugin_env):
    out = tmp_path / "errors"
    run = _eval(out, shared_cache, plugin_env)
    assert run.returncode == 1, run.stderr
    assert run.stderr.strip().splitlines()[-1] == (
        f"harness: 2 episodes ended in a method error (tracebacks in {out / 'errors'})")
    assert "Traceback" not in run.stderr
    records = sorted((json.loads(line) for line in (out / "records.jsonl").open()),
                     key=lambda r: r["episode"])
    assert [(r["status"], r["error_type"], r["error_message"]) for r in records] == [
        ("method_error", "RuntimeError", "the model ran out of ideas"),
        ("method_error", "ValueError", "bad tensor shape (3, 224)")]
    for record in records:  # every unfinished method step is a failure without an error
        assert [(s["success"], s["error_m"]) for s in record["steps"]] == [(False, None)] * 2
        text = (out / "errors" / f"si-{record['episode']}.txt").read_text()
        assert "Traceback (most recent call last)" in text
        assert f"{record['error_type']}: {record['error_message']}" in text
    stats = json.loads((out / "summary.json").read_text())["splits"]["si"]
    assert (stats["steps"], stats["success_rate"], stats["method_error_episodes"]) == (4, 0.0, 2)
    # the table over this run marks the cell with its counts and does not rank it, though
    # its 0.0 is the only number of the column (it is not printed bold)
    table = subprocess.run([sys.executable, "-m", "harness.cli", "table", str(out)],
                           capture_output=True, text=True, env=plugin_env)
    assert table.returncode == 0, table.stderr
    row = next(line for line in table.stdout.splitlines() if line.startswith("| misbehaving"))
    assert row.split(" | ")[2] == "0.0<sup>a</sup>" and "**0.0**" not in table.stdout
    assert ("- a: 2 of 2 episodes ended in a method error (scored as failed steps); "
            "not ranked.") in table.stdout


@pytest.mark.skipif(sys.version_info < (3, 11), reason="the traceback note needs 3.11")
def test_fail_fast_stops_at_the_first_with_its_traceback(tmp_path, shared_cache, plugin_env):
    out = tmp_path / "fail-fast"
    run = _eval(out, shared_cache, plugin_env, "--fail-fast")
    assert run.returncode == 1
    assert "Traceback (most recent call last)" in run.stderr
    assert "MethodFailed: misbehaving raised RuntimeError: the model ran out of ideas" in (
        run.stderr)
    assert 'raise RuntimeError("the model ran out of ideas")' in run.stderr  # the method's own
    assert not (out / "records.jsonl").exists() or not (out / "records.jsonl").read_text()
