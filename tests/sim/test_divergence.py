"""Divergence is reported with a typed error, never returned as a state."""

import numpy as np
import pytest

from harness.sim.errors import SimulationDiverged
from harness.sim.isolation import run_isolated
from harness.sim.protocol import SimState
from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.quiet_pybullet import pybullet as p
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


def test_a_thrown_vertex_is_put_back_and_counted():
    """The step guard (docs/simulator.md, "Contact glitches"): one vertex thrown 0.3 m in a
    step, as PyBullet's self-collision response sometimes does, goes back beside its
    neighbours, the repair is counted, and the cloth stays physical."""
    config = tiny()
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(square(config))
        sim.settle()
        x = sim.positions()
        sim._step()  # the guard now holds these positions as the last step's
        thrown = x.copy()
        thrown[40] += np.array([0.3, 0.0, -0.2])
        sim._call(p.resetMeshData, sim._cloth, vertices=thrown.tolist())
        before = sim._repairs
        after = sim._step()
        assert sim._repairs == before + 1
        assert np.linalg.norm(after[40] - x[40]) < 0.01
        sim.settle(0.2)
        assert sim.positions()[:, 2].min() > -0.005


def test_a_cloth_thrown_as_a_whole_is_an_instability():
    config = tiny()
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(square(config))
        sim._step()
        x = sim.positions() + np.array([0.0, 0.0, 0.2])
        sim._call(p.resetMeshData, sim._cloth, vertices=x.tolist())
        with pytest.raises(SimulationDiverged) as info:
            sim._step()
        assert info.value.cause == "speed"
