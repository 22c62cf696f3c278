"""What every test directory shares: one cache of initial states, oracle references and
demonstration datasets, and the order in which the tests are handed out.

Every file in the cache is written atomically (temp file + rename) and a dataset is built
under a lock beside it (harness/demos.py), so pytest-xdist workers share it safely: the
tests of tests/harness and tests/baselines that build the same tiny demonstrations or
settle the same cloths do it once per run.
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


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The tests marked `slow` first, each file's in their order: pytest-xdist hands tests
    out in collection order (after its groups, largest first), so a minute-long test
    collected late (tests/sim's, tests/test_provenance.py's) would otherwise run alone at
    the end while the other worker waits."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
