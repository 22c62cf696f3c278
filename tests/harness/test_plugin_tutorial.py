"""docs/plugins.md's tutorial plugin, installed from the page's own code blocks: listed,
evaluated with a preset and an override, and refused a misspelt option."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PAGE = REPO / "docs" / "plugins.md"
FILE_BLOCK = re.compile(r"```\w+\n# file: (\S+)\n(.*?)```", re.S)


def tutorial_files() -> dict[str, str]:
    """{relative path: text} of the page's blocks that start with `# file: PATH`."""
    return {path: body for path, body in FILE_BLOCK.findall(PAGE.read_text(encoding="utf-8"))}


def _harness(*args: str, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", *args], capture_output=True,
                          text=True, env=env)


@pytest.fixture(scope="module")
def tutorial_env(tmp_path_factory) -> dict[str, str]:
    source = tmp_path_factory.mktemp("tutorial") / "my-fold-plugin"
    files = tutorial_files()
    assert set(files) == {"pyproject.toml", "my_fold_plugin/__init__.py"}
    for path, body in files.items():
        (source / path).parent.mkdir(parents=True, exist_ok=True)
        (source / path).write_text(body, encoding="utf-8")
    target = source.parent / "site"
    # --no-deps: its one dependency, fold-harness, is the checkout under test
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--no-build-isolation", "--target", str(target), str(source)],
                   check=True, capture_output=True)
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(target), os.environ.get(
        "PYTHONPATH", "")])}


def test_the_tutorial_plugin_is_listed_and_evaluated(tmp_path, shared_cache, tutorial_env):
    listed = _harness("list", env=tutorial_env)
    assert listed.returncode == 0, listed.stderr
    assert "outermost" in listed.stdout and "fold the outermost cloth pixel" in listed.stdout
    out = tmp_path / "outermost"
    run = _harness("eval", "--method", "outermost", "--task", "corner", "--split", "si",
                   "--episodes", "1", "--preset", "tiny", "--method-preset", "short",
                   "--method-config", '{"fraction": 0.6}', "--out", str(out),
                   "--cache", str(shared_cache), "--no-progress", env=tutorial_env)
    assert run.returncode == 0, run.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "outermost"
    split = summary["splits"]["si"]
    assert split["method_steps"] >= 1 and split["refused_steps"] == 0
    assert split["method_error_episodes"] == 0
    run_json = json.loads((out / "run.json").read_text())
    assert run_json["method_config"] == {"fraction": 0.6}
    table = _harness("table", str(out), env=tutorial_env)
    assert table.returncode == 0 and "outermost" in table.stdout, table.stderr


def test_the_tutorial_plugin_refuses_a_misspelt_option(tmp_path, tutorial_env):
    run = _harness("eval", "--method", "outermost", "--task", "corner", "--preset", "tiny",
                   "--method-config", '{"fractoin": 0.6}', "--out", str(tmp_path / "o"),
                   env=tutorial_env)
    assert run.returncode == 2
    err = run.stderr.strip()
    assert len(err.splitlines()) == 1 and "'fractoin'" in err and "fraction" in err, err
