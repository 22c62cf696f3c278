"""Shared fixtures of the simulator tests."""

from __future__ import annotations

import pytest

from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.reference_episodes import square, tiny


@pytest.fixture(scope="module")
def settled():
    """(mesh, settled positions) of the tiny 0.3 m square, computed once per module."""
    config = tiny()
    mesh = square(config)
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh)
        sim.settle()
        return mesh, sim.positions()
