"""The harness tests' fixtures (the shared cache, `shared_cache`, is tests/conftest.py's:
the random-policy tests reuse the references the oracle tests computed)."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parents[2]


def script_module(relative: str) -> ModuleType:
    """The repository's script at `relative` (e.g. "benchmarks/tune_small.py"), imported
    as a module: benchmarks/ is not a package."""
    path = REPO / relative
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def plugin_site(tmp_path_factory) -> Path:
    """A directory in which tests/plugin_package is installed (pip install --target)."""
    base = tmp_path_factory.mktemp("plugin")
    # a private copy: pip builds in the source tree, and xdist workers install at once
    source = shutil.copytree(REPO / "tests" / "plugin_package", base / "source")
    target = base / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--no-build-isolation", "--target", str(target), str(source)],
                   check=True, capture_output=True)
    return target


@pytest.fixture(scope="session")
def plugin_env(plugin_site) -> dict[str, str]:
    """An environment in which tests/plugin_package's methods are installed plugins."""
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(plugin_site), os.environ.get(
        "PYTHONPATH", "")])}


@pytest.fixture
def plugins(plugin_site, plugin_env, monkeypatch) -> None:
    """tests/plugin_package's methods are installed plugins of this process, for one test:
    their directory is on sys.path, where `importlib.metadata` finds the entry points
    (harness/methods/registry.py reads them at each call), and on PYTHONPATH for any
    interpreter the run starts. The harness's episode servers are forked from its
    forkserver, which gives each child the parent's sys.path."""
    monkeypatch.setenv("PYTHONPATH", plugin_env["PYTHONPATH"])
    monkeypatch.syspath_prepend(str(plugin_site))
