"""Divergence is reported with a typed error, never returned as a state."""

import numpy as np
import pytest

from harness.sim.errors import SimulationDiverged
from harness.sim.isolation import run_isolated
from harness.sim.protocol import SimState
from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.reference_episodes import diverging_episode, square, tiny


def test_absurd_stiffness_raises_simulation_diverged():
    with pytest.raises(SimulationDiverged) as info:
        diverging_episode()
    assert info.value.cause in {"nan", "stretch", "workspace", "speed"}


def test_divergence_comes_back_typed_from_an_isolated_process():
    with pytest.raises(SimulationDiverged) as info:
        run_isolated(diverging_episode)
    assert info.value.cause in {"nan", "stretch", "workspace", "speed"} and info.value.detail


@pytest.mark.parametrize(("cause", "edit"), [
    ("nan", lambda x: x.__setitem__((3, 0), np.nan)),
    ("workspace", lambda x: x.__setitem__((3, 2), 5.0)),
    ("stretch", lambda x: x.__setitem__((3, 0), x[3, 0] + 0.3)),
])
def test_each_check_names_its_cause(cause, edit):
    config = tiny()
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(square(config))
        x = sim.positions()
        edit(x)
        with pytest.raises(SimulationDiverged) as info:
            sim.restore_state(SimState(positions=x))
        assert info.value.cause == cause
