"""A learned method without its `learning` extra: one line naming what to install.

The harness runs without torch (README "Quickstart"), so torch is made unimportable in a
fresh interpreter (`sys.modules[name] = None`, which Python's import system reads as "not
installed") instead of uninstalling anything.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness.methods.extras import learning_extra_line, missing_learning_module

REPO = Path(__file__).resolve().parents[2]
INSTALL = 'pip install -e ".[learning]"'


def _harness_without(modules: tuple[str, ...], *argv: str,
                     cwd: Path) -> subprocess.CompletedProcess:
    code = ("import sys\n"
            f"for name in {modules!r}:\n    sys.modules[name] = None\n"
            "from harness.cli import main\n"
            f"sys.exit(main({list(argv)!r}))\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get(
        "PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("argv", [
    ("eval", "--method", "bifold", "--task", "corner", "--preset", "tiny", "--episodes", "1",
     "--split", "si", "--allow-untrained", "--method-preset", "tiny"),
    ("train", "--method", "deng", "--task", "corner", "--preset", "tiny", "--episodes", "1",
     "--out", "ckpt"),
    ("run", "--method", "cliport", "--task", "corner", "--preset", "tiny", "--demos", "1"),
])
def test_without_torch_a_learned_method_is_one_line_naming_the_extra(argv, tmp_path):
    done = _harness_without(("torch",), *argv, "--cache", str(tmp_path / "cache"),
                            cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert INSTALL in lines[0] and "fold-harness[learning]" in lines[0]
    assert f"method {argv[2]!r}" in lines[0] and "'torch'" in lines[0]
    assert "{" not in lines[0]  # no config dump
    # refused before any work: no demonstrations, no run directory
    assert not (tmp_path / "cache" / "datasets").exists() and not (tmp_path / "runs").exists()


def test_a_missing_module_found_later_is_one_line_too(tmp_path):
    """torch there, torch_geometric not: Deng's model fails to build in the config check
    before the episodes, with the same line instead of its 900-character config."""
    done = _harness_without(("torch_geometric",), "eval", "--method", "deng", "--task",
                            "corner", "--preset", "tiny", "--episodes", "1", "--split", "si",
                            "--allow-untrained", "--method-preset", "tiny", "--cache",
                            str(tmp_path / "cache"), "--out", str(tmp_path / "out"),
                            cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line == "harness: error: " + learning_extra_line("deng", "torch_geometric")
    assert INSTALL in line


def test_the_missing_module_is_found_through_the_causes(monkeypatch):
    def failed(module: str) -> BaseException:
        try:
            try:
                exec(f"import {module}")
            except ModuleNotFoundError as err:
                raise RuntimeError("building the model failed") from err
        except RuntimeError as err:
            return err
        raise AssertionError(f"{module} imported")

    assert missing_learning_module(failed("a_module_of_no_extra")) is None
    # an installed package's missing submodule is a version mismatch, not a missing extra
    assert missing_learning_module(failed("torch.not_a_submodule_of_torch")) is None
    monkeypatch.setitem(sys.modules, "peft", None)  # as if not installed
    assert missing_learning_module(failed("peft.tuners")) == "peft"
    assert missing_learning_module(RuntimeError("x")) is None
