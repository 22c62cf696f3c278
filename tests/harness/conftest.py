"""Shared fixtures: one cache of initial states and oracle references for all workers.

Every file in the cache is written atomically (temp file + rename), so pytest-xdist
workers can share it safely, and the random-policy tests reuse the references the oracle
tests computed.
"""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory) -> Path:
    root = tmp_path_factory.getbasetemp()
    # under xdist each worker has its own basetemp; their parent is common to the run
    base = root.parent if root.name.startswith("popen-gw") else root
    path = base / "shared-fold-harness-cache"
    path.mkdir(exist_ok=True)
    return path
