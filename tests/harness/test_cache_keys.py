"""Every cache and run identity is keyed by the revisions of the code that fills it.

No simulation: these check the keys. tests/golden/ checks that the bytes behind a key
do not change while the key stays (docs/simulator.md, "Changing behaviour").
"""

from __future__ import annotations

from pathlib import Path

import pytest

import harness.protocol.revisions as revisions
import harness.sim.config as sim_config
from harness.camera import Camera
from harness.demos import DemoConfig
from harness.evaluation import EvalConfig
from harness.protocol.episodes import RolloutSpec
from harness.protocol.references import reference_key
from harness.sim.initial_states import InitialStateSpec, cache_key
from tasks import get_task

# Keys at the first revisions, which add nothing to a key: the caches made by the code from
# before the revisions existed keep them. Pinned so that this stays true.
FIRST_REVISION_KEYS = {
    "initial_state": "4d4045cd5a46bdefa0cc91fd",
    "reference": "46b37b032fb5fca4edc0",
    "dataset": "all-a06dae5b882adbae",
}


def _keys() -> dict[str, object]:
    """One key of each kind, for the default preset."""
    from harness.data import dataset_path_for

    config = sim_config.get_preset("default")
    spec = InitialStateSpec(kind="square", width=0.3, height=0.3)
    plan = get_task("corner").plan("si", 0)
    return {
        "sim_config": config.key(),
        "initial_state": cache_key(spec, config),
        "reference": reference_key(RolloutSpec.oracle(plan, "default", Camera(), None)),
        "dataset": dataset_path_for("cache", DemoConfig(task="all").parameters()).name,
        "identity": EvalConfig(method="oracle", task="corner", out=Path("run")).identity(),
    }


@pytest.fixture(autouse=True)
def first_revisions(monkeypatch: pytest.MonkeyPatch) -> None:
    """Both revisions at their first value, whatever they are now: the pins below are
    those keys, and a later revision must move every key away from them."""
    monkeypatch.setattr(sim_config, "SIM_BEHAVIOUR_REVISION", sim_config.FIRST_SIM_REVISION)
    monkeypatch.setattr(revisions, "DEMO_GENERATOR_REVISION",
                        revisions.FIRST_DEMO_GENERATOR_REVISION)


def test_first_revisions_keep_the_keys_from_before_the_revisions():
    keys = _keys()
    assert {name: keys[name] for name in FIRST_REVISION_KEYS} == FIRST_REVISION_KEYS
    assert "sim_revision" not in keys["sim_config"]
    assert "generator_revision" not in keys["identity"]


def test_a_simulator_revision_changes_every_key(monkeypatch: pytest.MonkeyPatch):
    before = _keys()
    monkeypatch.setattr(sim_config, "SIM_BEHAVIOUR_REVISION", sim_config.FIRST_SIM_REVISION + 1)
    after = _keys()
    assert after["sim_config"]["sim_revision"] == sim_config.FIRST_SIM_REVISION + 1
    changed = sorted(name for name in before if before[name] != after[name])
    assert changed == sorted(before)


def test_a_generator_revision_changes_what_the_oracle_rolls_out(monkeypatch: pytest.MonkeyPatch):
    """References, datasets and runs follow the task plans and the oracle; a settled
    initial state does not, so its key stays."""
    before = _keys()
    monkeypatch.setattr(revisions, "DEMO_GENERATOR_REVISION",
                        revisions.FIRST_DEMO_GENERATOR_REVISION + 1)
    after = _keys()
    changed = sorted(name for name in before if before[name] != after[name])
    assert changed == ["dataset", "identity", "reference"]
    assert after["identity"]["generator_revision"] == revisions.FIRST_DEMO_GENERATOR_REVISION + 1
