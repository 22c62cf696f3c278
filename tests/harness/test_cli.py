"""The command line: listing, one-line errors, resuming a killed run, plugins."""

from __future__ import annotations

import contextlib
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

REPO = Path(__file__).resolve().parents[2]


def _harness(*args: str) -> SimpleNamespace:
    """`harness args` in this process: its exit status and what it printed (a test that
    needs the plugins takes the `plugins` fixture, which installs them here)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def test_list_names_tasks_splits_methods(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("corner", "triangle", "half", "tshirt", "trousers", "si", "usi", "ut",
                 "oracle", "random"):
        assert name in out


@pytest.mark.parametrize(("args", "bad", "valid"), [
    (["--task", "towel", "--method", "oracle"], "'towel'", "corner"),
    (["--task", "corner", "--method", "magic"], "'magic'", "oracle"),
    (["--task", "corner", "--method", "oracle", "--split", "si,xx"], "'xx'", "usi"),
    (["--task", "corner", "--method", "oracle", "--preset", "huge"], "'huge'", "tiny"),
])
def test_bad_names_give_one_line_errors(args, bad, valid, tmp_path, capsys):
    assert main(["eval", *args, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert bad in err and valid in err


def _eval_cmd(out: Path, cache: Path) -> list[str]:
    return ["eval", "--method", "oracle", "--task", "triangle", "--split", "si",
            "--episodes", "3", "--preset", "tiny", "--out", str(out), "--cache", str(cache),
            "--no-progress"]


@pytest.mark.slow
def test_killed_run_resumes_without_redoing_episodes(tmp_path, shared_cache):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "harness.cli", *_eval_cmd(out, shared_cache)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    records = out / "records.jsonl"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if records.exists() and records.read_text().count("\n") >= 1:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = records.read_text().splitlines()
    assert 1 <= len(before) < 3, "the run should have been killed midway"
    assert not (out / "summary.json").exists()

    assert _harness(*_eval_cmd(out, shared_cache)).returncode == 0
    after = records.read_text().splitlines()
    assert after[: len(before)] == before  # finished episodes kept, not redone
    assert len(after) == 3
    assert sorted(json.loads(line)["episode"] for line in after) == [0, 1, 2]

    fresh = tmp_path / "uninterrupted"
    assert _harness(*_eval_cmd(fresh, shared_cache)).returncode == 0
    assert (out / "summary.json").read_text() == (fresh / "summary.json").read_text()
    # seconds live apart from the numbers (harness/protocol/timings.py): one line per episode run
    timings = json.loads((fresh / "timings.json").read_text())
    assert timings["episodes_timed"] == 3 and timings["episode_seconds_total"] > 0
    assert timings["act_calls"] == 0  # the privileged oracle acts inside its servers


@pytest.mark.slow
def test_plugin_package_is_listed_and_evaluated(tmp_path, shared_cache, plugins):
    listed = _harness("list")
    assert listed.returncode == 0 and "centre" in listed.stdout, listed.stderr
    run = _harness("eval", "--method", "centre", "--task", "corner", "--split", "ut",
                   "--episodes", "1", "--preset", "tiny", "--out", str(tmp_path / "plugin"),
                   "--cache", str(shared_cache), "--no-progress")
    assert run.returncode == 0, run.stderr
    summary = json.loads((tmp_path / "plugin" / "summary.json").read_text())
    assert summary["method"] == "centre"
    assert summary["splits"]["ut"]["method_steps"] == 1 and summary["splits"]["ut"]["steps"] == 4
    timings = json.loads((tmp_path / "plugin" / "timings.json").read_text())
    assert timings["act_calls"] == 1 and 0 < timings["act_seconds_mean"] < 1.0

    # a plugin that needs training: `run` chains demos, training, checkpoint and evaluation
    out = tmp_path / "learned"
    run = _harness("run", "--method", "mean_place", "--task", "corner", "--split", "ut",
                   "--episodes", "1", "--demos", "2", "--preset", "tiny", "--out", str(out),
                   "--cache", str(shared_cache), "--no-progress")
    assert run.returncode == 0, run.stderr
    assert "| mean_place | corner |" in run.stdout
    saved = json.loads((out / "checkpoint" / "policy.json").read_text())
    assert saved["policy"] == "mean_place" and len(saved["config"]["place_px"]) == 2
    timing = json.loads((out / "checkpoint" / "training_timing.json").read_text())
    assert timing["train_seconds"] >= 0 and timing["device"] == "auto"
    # a second `run` reuses the finished checkpoint: its sitting adds to the first's
    again = _harness("run", "--method", "mean_place", "--task", "corner", "--split", "ut",
                     "--episodes", "1", "--demos", "2", "--preset", "tiny", "--out", str(out),
                     "--cache", str(shared_cache), "--no-progress")
    assert again.returncode == 0, again.stderr
    reused = json.loads((out / "checkpoint" / "training_timing.json").read_text())
    assert reused["sittings"][0]["seconds"] == timing["train_seconds"]
    assert len(reused["sittings"]) == 2
    assert reused["train_seconds"] == pytest.approx(
        sum(s["seconds"] for s in reused["sittings"]), abs=0.15)
    assert json.loads((out / "summary.json").read_text())["checkpoint"] == str(out / "checkpoint")

    # one model on all five tasks (`train --task all`), evaluated on one task by checkpoint
    multi = tmp_path / "multi"
    train = _harness("train", "--method", "mean_place", "--task", "all", "--episodes", "1",
                     "--preset", "tiny", "--out", str(multi), "--cache", str(shared_cache),
                     "--no-progress")
    assert train.returncode == 0, train.stderr
    trained_on = json.loads((multi / "training.json").read_text())["dataset_parameters"]
    assert trained_on["tasks"] == ["corner", "triangle", "half", "tshirt", "trousers"]
    run = _harness("eval", "--method", "mean_place", "--task", "half", "--checkpoint",
                   str(multi), "--split", "si", "--episodes", "1", "--preset", "tiny",
                   "--out", str(tmp_path / "multi-eval"), "--cache", str(shared_cache),
                   "--no-progress")
    assert run.returncode == 0, run.stderr
    assert "| mean_place | half |" in run.stdout

# -- one-line errors, validation, listing ---------------------------------------------


def _one_line_error(argv: list[str], capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("harness: error: "), err
    return err.removeprefix("harness: error: ")


def _eval_args(out: Path, cache: Path, *extra: str) -> list[str]:
    return ["eval", "--method", "oracle", "--task", "corner", "--split", "ut", "--episodes",
            "1", "--preset", "tiny", "--out", str(out), "--cache", str(cache), "--no-progress",
            *extra]


def test_unusable_out_and_cache_are_one_line_errors(tmp_path, shared_cache, capsys):
    """An --out or cache that is a file, or under one, is refused in one line. Running as
    root, permission bits cannot make a directory unwritable, so the
    unwritable case is a path under a regular file (mkdir fails as it would on a read-only
    disk); the probe-file check behind it is the same for both."""
    a_file = tmp_path / "a-file"
    a_file.write_text("not a directory")
    assert _one_line_error(_eval_args(a_file, shared_cache), capsys) == (
        f"--out {a_file} is a file, not a directory")
    under = a_file / "run"
    assert _one_line_error(_eval_args(under, shared_cache), capsys) == (
        f"--out {under} is under {a_file}, which is a file")
    cache = a_file / "cache"
    assert _one_line_error(_eval_args(tmp_path / "o", cache), capsys) == (
        f"the cache {cache} is under {a_file}, which is a file")
    assert _one_line_error(["demos", "--task", "corner", "--episodes", "1", "--preset", "tiny",
                            "--cache", str(cache), "--no-progress"], capsys) == (
        f"the cache {cache} is under {a_file}, which is a file")


@pytest.mark.parametrize(("argv", "message"), [
    (["eval", "--method", "oracle", "--episodes", "0"], "--episodes must be at least 1, got 0"),
    (["eval", "--method", "oracle", "--episodes", "-3"],
     "--episodes must be at least 1, got -3"),
    (["eval", "--method", "oracle", "--workers", "0"], "--workers must be at least 1, got 0"),
    (["demos", "--episodes", "0"], "--episodes must be at least 1, got 0"),
    (["demos", "--workers", "-1"], "--workers must be at least 1, got -1"),
    (["eval", "--method", "random", "--method-config", '{"bogus": 1}'],
     "unknown random config key 'bogus'; valid keys: (none)"),
    (["eval", "--method", "oracle", "--method-config", '{"bogus": 1}'],
     "unknown oracle config key 'bogus'; valid keys: pick_offset_m"),
    (["eval", "--method", "oracle", "--method-preset", "huge"],
     "unknown preset 'huge' for method 'oracle'; valid presets: (none)"),
    (["eval", "--method", "random", "--method-preset", "tiny"],
     "unknown preset 'tiny' for method 'random'; valid presets: (none)"),
])
def test_bad_counts_and_configs_are_refused_in_one_line(argv, message, tmp_path, capsys):
    """Counts below 1 and unknown config keys or presets are refused in one line, before
    any record is written."""
    out = tmp_path / "o"
    full = [*argv, "--task", "corner", "--preset", "tiny", "--cache", str(tmp_path / "c"),
            "--no-progress", "--out", str(out)]
    assert _one_line_error(full, capsys) == message
    assert not (out / "records.jsonl").exists()


def test_list_aligns_columns_to_the_longest_name(plugin_env):
    # a fresh interpreter: this one lists the methods other test modules registered too
    listed = subprocess.run([sys.executable, "-m", "harness.cli", "list"], capture_output=True,
                            text=True, env=plugin_env)
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    methods = lines[lines.index("methods:") + 1:]
    assert any(line.split()[0] == "misbehaving" for line in methods)  # 11 characters
    tasks = lines[1:lines.index("methods:") - 1]
    width = max(len(line.split()[0]) for line in methods + tasks)
    for line in methods + tasks:
        name = line.split()[0]
        assert line.startswith(f"  {name}") and line[2 + width] == " " and line[3 + width] != " "


def test_list_into_a_closed_pipe_ends_quietly():
    """`harness list | head` ends quietly, with no BrokenPipeError traceback."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader has already gone, as `head` does
    try:
        done = subprocess.run([sys.executable, "-m", "harness.cli", "list"], stdout=write_end,
                              stderr=subprocess.PIPE, text=True)
    finally:
        os.close(write_end)
    assert done.stderr == ""
    assert done.returncode == 1
