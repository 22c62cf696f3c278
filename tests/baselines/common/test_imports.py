"""baselines.common stays off the evaluation protocol: it may import harness.types and
harness.data, never harness.evaluation, harness.episodes, harness.sim, harness.cli or tasks
(DESIGN.md, "Learned methods"). Each module is imported in a fresh interpreter, so what
another test imported cannot hide (or fake) a violation."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("safetensors")

import baselines.common

FORBIDDEN = ("harness.evaluation", "harness.episodes", "harness.sim", "harness.cli", "tasks")
MODULES = ["baselines.common"] + [
    f"baselines.common.{m.name}" for m in pkgutil.iter_modules(baselines.common.__path__)]
ROOT = Path(__file__).resolve().parents[3]

PROBE = """
import importlib, json, sys
for name in sys.argv[1:]:
    importlib.import_module(name)
print(json.dumps(sorted(sys.modules)))
"""


def test_every_module_is_checked():
    assert {"baselines.common.heatmaps", "baselines.common.augment",
            "baselines.common.checkpoint", "baselines.common.trainer"} <= set(MODULES)


def test_no_protocol_module_is_imported():
    done = subprocess.run([sys.executable, "-c", PROBE, *MODULES], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    loaded = json.loads(done.stdout.splitlines()[-1])
    bad = [m for m in loaded if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]
    assert not bad, f"baselines.common pulls in protocol modules: {bad}"


def test_the_package_itself_imports_no_torch():
    done = subprocess.run([sys.executable, "-c", PROBE, "baselines.common"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "torch" not in json.loads(done.stdout.splitlines()[-1])
