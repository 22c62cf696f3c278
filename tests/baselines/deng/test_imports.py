"""baselines.deng follows baselines.common's rule (tests/baselines/common/test_imports.py):
no evaluation-protocol module is imported, and the module the entry points name imports
no torch, transformers or torch_geometric (`harness list` loads it). Each check runs in a
fresh interpreter, so what other tests imported cannot hide a violation."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")
pytest.importorskip("torch_geometric")

import baselines.deng

FORBIDDEN = ("harness.evaluation", "harness.episodes", "harness.sim", "harness.cli", "tasks")
MODULES = ["baselines.deng"] + [
    f"baselines.deng.{m.name}" for m in pkgutil.iter_modules(baselines.deng.__path__)]
ROOT = Path(__file__).resolve().parents[3]
PROBE = """
import importlib, json, sys
for name in sys.argv[1:]:
    importlib.import_module(name)
print(json.dumps(sorted(sys.modules)))
"""


def _loaded(*modules: str) -> list[str]:
    done = subprocess.run([sys.executable, "-c", PROBE, *modules], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.splitlines()[-1])


def test_every_module_is_checked():
    assert {"baselines.deng.model", "baselines.deng.gnn", "baselines.deng.points",
            "baselines.deng.policy", "baselines.deng.training",
            "baselines.deng.method"} <= set(MODULES)


def test_no_protocol_module_is_imported():
    bad = [m for m in _loaded(*MODULES)
           if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]
    assert not bad, f"baselines.deng pulls in protocol modules: {bad}"


def test_the_method_module_imports_no_torch():
    loaded = _loaded("baselines.deng.method")
    assert not {"torch", "transformers", "torch_geometric"} & set(loaded)
