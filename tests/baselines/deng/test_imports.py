"""baselines.deng follows baselines.common's rule (tests/baselines/common/test_imports.py):
no evaluation-protocol module is imported, and the module the entry points name imports
no torch, transformers or torch_geometric (`harness list` loads it). Each check runs in a
fresh interpreter (tests/baselines/conftest.py), so what other tests imported cannot hide
a violation."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")
pytest.importorskip("torch_geometric")


def test_no_module_imports_the_protocol(import_rules):
    import_rules.check_package("baselines.deng",
                               {"model", "gnn", "points", "loss", "learner", "method"})


def test_the_method_module_imports_no_torch(import_rules):
    loaded = import_rules.loaded("baselines.deng.method")
    assert not {"torch", "transformers", "torch_geometric"} & set(loaded)
