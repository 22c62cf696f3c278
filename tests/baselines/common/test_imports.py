"""baselines.common stays off the evaluation protocol: it may import harness.types and
harness.data, never harness.evaluation, harness.protocol.episodes, harness.sim, harness.cli or tasks
(docs/architecture.md, "Learned methods"). Each module is imported in a fresh interpreter,
so what another test imported cannot hide (or fake) a violation (tests/baselines/conftest.py)."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("safetensors")


def test_no_module_imports_the_protocol(import_rules):
    import_rules.check_package("baselines.common", {"heatmaps", "augment", "checkpoint", "trainer",
                                                    "decoder", "data", "learned", "learner",
                                                    "policy", "readout", "release", "arms"})


def test_the_package_itself_imports_no_torch(import_rules):
    assert "torch" not in import_rules.loaded("baselines.common")


def test_the_options_import_no_torch(import_rules):
    """The configs inherit them, and the light Method plugins import the configs."""
    assert "torch" not in import_rules.loaded("baselines.common.options")


def test_the_skeleton_imports_no_torch(import_rules):
    """The method classes the `harness.methods` entry points name subclass it."""
    assert "torch" not in import_rules.loaded("baselines.common.learned")
