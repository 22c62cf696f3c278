"""Helpers every learned method's tests share, as fixtures (`--import-mode=importlib` puts
no conftest on the import path, so test modules cannot import them by name):

    import_rules   the import rule of baselines/common/__init__.py, checked in a fresh
                   interpreter (tests/baselines/*/test_imports.py)
    one_step       one AdamW step on a fixed batch: the loss before and after it
    offline        no hub and no network: any connection attempt fails the test

No torch at import: the tests that need it skip themselves where it is missing.
"""

from __future__ import annotations

import json
import pkgutil
import socket
import subprocess
import sys
from collections.abc import Callable
from importlib import import_module
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

# the evaluation protocol no learned method's code may import (baselines/common/__init__.py)
FORBIDDEN = (
    "harness.evaluation", "harness.protocol.episodes", "harness.sim", "harness.cli", "tasks",
)
ROOT = Path(__file__).resolve().parents[2]
PROBE = """
import importlib, json, sys
for name in sys.argv[1:]:
    importlib.import_module(name)
print(json.dumps(sorted(sys.modules)))
"""


def package_modules(package: str) -> list[str]:
    """`package` and each of its modules, by name."""
    path = import_module(package).__path__
    return [package] + [f"{package}.{m.name}" for m in pkgutil.iter_modules(path)]


def loaded(*modules: str) -> list[str]:
    """Every module a fresh interpreter holds once it has imported `modules`: what other
    tests imported cannot hide (or fake) a violation."""
    # importing torch, transformers and torch_geometric takes seconds, but minutes on a
    # busy machine: the limit only catches a hang
    done = subprocess.run([sys.executable, "-c", PROBE, *modules], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.splitlines()[-1])


def check_package(package: str, expected: set[str]) -> None:
    """Every module of `package` (among them `expected`, by short name, so that a rename
    cannot quietly drop one from the check) imports no evaluation-protocol module."""
    modules = package_modules(package)
    assert {f"{package}.{name}" for name in expected} <= set(modules)
    bad = [m for m in loaded(*modules) if any(m == f or m.startswith(f + ".") for f in FORBIDDEN)]
    assert not bad, f"{package} pulls in protocol modules: {bad}"


@pytest.fixture(scope="session")
def import_rules() -> SimpleNamespace:
    return SimpleNamespace(check_package=check_package, loaded=loaded)


def one_training_step(model: Any, loss_fn: Callable[[Any, Any], Any], batch: Any,
                      lr: float) -> tuple[float, float]:
    """(loss before, loss after) one AdamW step (no weight decay) on `batch`, over the
    trainable parameters. The step's gradients stay on the parameters for the caller to
    check where they went."""
    import torch

    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad],
                                  lr=lr, weight_decay=0.0)
    before = loss_fn(model, batch)
    optimizer.zero_grad()
    before.backward()
    optimizer.step()
    return before.item(), loss_fn(model, batch).item()


@pytest.fixture(scope="session")
def one_step() -> Callable[..., tuple[float, float]]:
    return one_training_step


@pytest.fixture
def offline(monkeypatch):
    """No hub, and no network at all: any connection attempt fails the test."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("TRANSFORMERS_OFFLINE", "1")
    import huggingface_hub.constants

    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)

    def refuse(*args, **kwargs):
        raise AssertionError(f"network access while offline: {args}")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
