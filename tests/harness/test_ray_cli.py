"""`--executor` and `--ray-address`: bad input is one line, and Ray stays optional.

No Ray cluster here: these run whether Ray is installed or not, and the one that needs Ray
to be missing hides it (an import of a module set to None in sys.modules fails, as it
does where Ray was never installed).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from harness.cli import main

EVAL = ["eval", "--method", "random", "--task", "triangle", "--split", "si", "--episodes",
        "1", "--preset", "tiny", "--no-progress"]


def _one_line_error(argv: list[str], capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("harness: error: "), err
    return err.removeprefix("harness: error: ")


@pytest.mark.parametrize("command", [
    EVAL,
    ["demos", "--task", "triangle", "--episodes", "1", "--preset", "tiny", "--no-progress"],
    ["run", *EVAL[1:], "--demos", "1"],
    ["train", "--method", "random", "--task", "triangle", "--episodes", "1", "--preset",
     "tiny", "--no-progress", "--out", "CKPT"],
])
def test_an_unknown_executor_names_itself_and_the_choices(command, tmp_path, capsys):
    argv = [a if a != "CKPT" else str(tmp_path / "ckpt") for a in command]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "out")]
    argv += ["--cache", str(tmp_path / "cache"), "--executor", "foo"]
    assert _one_line_error(argv, capsys) == "unknown executor 'foo'; valid executors: local, ray"
    assert not (tmp_path / "out" / "records.jsonl").exists()


def test_a_ray_address_without_the_ray_executor_is_refused(tmp_path, capsys):
    argv = [*EVAL, "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c"),
            "--ray-address", "10.0.0.1:6379"]
    assert _one_line_error(argv, capsys) == (
        "--ray-address 10.0.0.1:6379 needs --executor ray (the executor is local)")


def test_the_ray_executor_without_ray_says_how_to_install_it(tmp_path):
    argv = [*EVAL, "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c"),
            "--executor", "ray"]
    script = ("import sys; sys.modules['ray'] = None\n"
              "from harness.cli import main\n"
              f"sys.exit(main({argv!r}))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == ("harness: error: --executor ray needs Ray, which is not "
                                   "installed here: pip install fold-harness[ray]")
    assert not (tmp_path / "o" / "records.jsonl").exists()


def test_the_local_executor_imports_no_ray(tmp_path, shared_cache):
    """Local multiprocessing stays the default and never loads Ray, installed or not."""
    argv = [*EVAL, "--out", str(tmp_path / "o"), "--cache", str(shared_cache)]
    script = ("import sys\n"
              "from harness.cli import main\n"
              f"code = main({argv!r})\n"
              "assert 'ray' not in sys.modules, 'ray was imported'\n"
              "sys.exit(code)")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "o" / "summary.json").exists()
