"""Cloth simulation: meshes, camera, the ClothSim protocol and the PyBullet backend.

Public API:
    SimConfig, PRESETS, get_preset          typed configuration and named presets
    PyBulletClothSim                        the default ClothSim backend
    ClothSim, GripperMove, PickPlaceParams, PickPlaceReport, RenderedFrame, SimState
    SimulationError, SimulationDiverged, EmptyGraspError
    run_isolated, isolated_map              one fresh process per episode (determinism)
    InitialStateSpec, settled_initial_state, initial_cloth   cached settled starting cloths
"""

from harness.camera import Camera
from harness.sim.config import PRESETS, SimConfig, get_preset
from harness.sim.errors import EmptyGraspError, SimulationDiverged, SimulationError
from harness.sim.initial_states import InitialStateSpec, initial_cloth, settled_initial_state
from harness.sim.isolation import isolated_map, run_isolated
from harness.sim.mesh import ClothMesh, placed
from harness.sim.protocol import (
    ClothSim,
    GripperMove,
    PickPlaceParams,
    PickPlaceReport,
    RenderedFrame,
    SimState,
)
from harness.sim.pybullet_backend import PyBulletClothSim

__all__ = [
    "PRESETS",
    "Camera",
    "ClothMesh",
    "ClothSim",
    "EmptyGraspError",
    "GripperMove",
    "InitialStateSpec",
    "PickPlaceParams",
    "PickPlaceReport",
    "PyBulletClothSim",
    "RenderedFrame",
    "SimConfig",
    "SimState",
    "SimulationDiverged",
    "SimulationError",
    "get_preset",
    "initial_cloth",
    "isolated_map",
    "placed",
    "run_isolated",
    "settled_initial_state",
]
