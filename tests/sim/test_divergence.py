"""Divergence is reported with a typed error, never returned as a state."""

import numpy as np
import pytest

from harness.sim.errors import SimulationDiverged
from harness.sim.isolation import run_isolated
from harness.sim.protocol import SimState
from harness.sim.pybullet_backend import PyBulletClothSim, spread_over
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


def test_spread_over_follows_edges_inside_the_region_only():
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [5, 6]])
    region = np.array([True, True, True, False, True, True, True])
    seeds = np.zeros(7, dtype=bool)
    seeds[0] = True
    # 0-1-2 joined; 3 is outside, so 4 is cut off; 5-6 have no seed
    assert spread_over(edges, region, seeds).tolist() == [True, True, True, False, False,
                                                          False, False]
    assert not spread_over(edges, region, np.zeros(7, dtype=bool)).any()


@pytest.mark.parametrize("spread", [True, False])
def test_the_stretched_rim_of_a_thrown_patch_is_repaired_with_it(spread):
    """Vertex 40 is thrown 0.3 m; its neighbour 41, whose edges were already stretched
    1.75x (so not a glitch by itself: a slip's recoil looks like that) moves 6 cm in the
    same step, 29 m/s, under glitch_throw_speed. With glitch_spread it goes back with
    40; without, it keeps its move (Trousers si seed 2 of `random` diverged that way)."""
    config = tiny().replace(glitch_spread=spread)
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(square(config))
        sim.settle()
        x = sim.positions()
        before = x.copy()
        before[41, 0] += 0.5 * np.linalg.norm(x[41] - x[40])
        assert sim._vertex_stretch(before)[41] > config.glitch_max_stretch
        assert 0.06 / config.timestep < config.glitch_throw_speed
        now = before.copy()
        now[40] += np.array([0.3, 0.0, -0.2])
        now[41, 0] += 0.06
        sim._call(p.resetMeshData, sim._cloth, vertices=now.tolist())
        sim._last_x = before
        after = sim._step()
        # 40 goes back, shifted by its kept neighbours' mean step (41's 6 cm without spread)
        assert np.linalg.norm(after[40] - before[40]) < (0.01 if spread else 0.03)
        rim_move = float(np.linalg.norm(after[41] - before[41]))
        assert (rim_move < 0.01) if spread else (rim_move > 0.05)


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
