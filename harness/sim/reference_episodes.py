"""Small, self-contained simulator episodes on tiny cloths (tests, smoke runs, benchmarks).

They live in the package, not under tests/, because the isolation machinery sends them to
fresh processes by module name, which must be importable there.
"""

from __future__ import annotations

import numpy as np

from harness.sim.config import SimConfig, get_preset
from harness.sim.garments import make_cloth_mesh
from harness.sim.mesh import ClothMesh, placed
from harness.sim.protocol import GripperMove, PickPlaceParams
from harness.sim.pybullet_backend import PyBulletClothSim

SIDE = 0.3


def tiny() -> SimConfig:
    return get_preset("tiny")


def square(config: SimConfig, rotation_deg: float = 0.0) -> ClothMesh:
    mesh = make_cloth_mesh("square", SIDE, SIDE, config.vertices_per_side)
    return placed(mesh, rotation_deg, (0.0, 0.0)) if rotation_deg else mesh


def keypoint(mesh: ClothMesh, positions: np.ndarray, name: str) -> np.ndarray:
    return positions[mesh.keypoints[mesh.keypoint_names.index(name)]]


def corner_to_center_episode(rotation_deg: float = 10.0) -> np.ndarray:
    """A whole small episode (load, settle, one fold); returns the final positions."""
    config = tiny()
    mesh = square(config, rotation_deg)
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh, appearance_seed=1)
        sim.settle()
        x = sim.positions()
        pick = keypoint(mesh, x, "bottom_right")
        place = 0.9 * keypoint(mesh, x, "center") + 0.1 * pick
        sim.pick_and_place([GripperMove(tuple(pick), tuple(place))], PickPlaceParams())
        return sim.positions()


def diverging_episode() -> None:
    """Absurd stiffness for the timestep: the explicit springs explode within a second."""
    config = tiny().replace(spring_stiffness=1e5, timestep=1 / 60)
    mesh = square(config)
    mesh = mesh.with_vertices(mesh.vertices + np.array([0.0, 0.0, 0.05]))
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh)
        sim.settle()


def replay_world_moves(task: str, split: str, seed: int, moves: list, config: SimConfig
                       ) -> np.ndarray:
    """Replay (pick, place) world points on the settled cloth of a task episode; returns
    the final positions (SimulationDiverged if it blew up). Run it through
    harness.sim.isolation: PyBullet keeps state between episodes in one process."""
    from harness.sim.initial_states import initial_cloth
    from tasks import get_task

    cloth = get_task(task).plan(split, seed).cloth
    mesh = initial_cloth(cloth, config, None)
    params = PickPlaceParams(lift_height=0.1, speed=config.gripper_speed)
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh, appearance_seed=cloth.appearance_seed)
        for pick, place in moves:
            sim.pick_and_place([GripperMove(tuple(pick), tuple(place))], params)
        return sim.positions()
