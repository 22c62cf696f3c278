"""Shared fixtures: one cache of initial states and oracle references for all workers.

Every file in the cache is written atomically (temp file + rename), so pytest-xdist
workers can share it safely, and the random-policy tests reuse the references the oracle
tests computed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory) -> Path:
    root = tmp_path_factory.getbasetemp()
    # under xdist each worker has its own basetemp; their parent is common to the run
    base = root.parent if root.name.startswith("popen-gw") else root
    path = base / "shared-fold-harness-cache"
    path.mkdir(exist_ok=True)
    return path


@pytest.fixture(scope="session")
def plugin_env(tmp_path_factory) -> dict[str, str]:
    """An environment in which tests/plugin_package's methods are installed plugins."""
    base = tmp_path_factory.mktemp("plugin")
    # a private copy: pip builds in the source tree, and xdist workers install at once
    source = shutil.copytree(REPO / "tests" / "plugin_package", base / "source")
    target = base / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--no-build-isolation", "--target", str(target), str(source)],
                   check=True, capture_output=True)
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(target), os.environ.get(
        "PYTHONPATH", "")])}

