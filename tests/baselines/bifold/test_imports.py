"""baselines.bifold follows baselines.common's rule (tests/baselines/common/test_imports.py):
no evaluation-protocol module is imported, and the module the entry points name imports
neither torch nor transformers (`harness list` loads it). Each check runs in a fresh
interpreter (tests/baselines/conftest.py), so what other tests imported cannot hide a
violation."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")


def test_no_module_imports_the_protocol(import_rules):
    import_rules.check_package("baselines.bifold",
                               {"model", "towers", "inputs", "loss", "learner", "method",
                                "data", "official"})


def test_the_method_module_imports_no_torch(import_rules):
    loaded = import_rules.loaded("baselines.bifold.method")
    assert "torch" not in loaded and "transformers" not in loaded
