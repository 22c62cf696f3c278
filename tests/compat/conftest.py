"""Hand-built SoftGym-style cached starts: the shapes SoftGym and Deng et al. store."""

from __future__ import annotations

import numpy as np
import pytest

SPACING = 0.00625


def flat_start(dimx: int, dimy: int, angle_deg: float = 0.0) -> tuple[dict, dict]:
    """A (config, state) pair as SoftGym caches it: a flat grid of particles in FleX's
    y-up frame (x, z in the ground plane), rotated about the vertical, 5 mm up."""
    xs = (np.arange(dimx) - (dimx - 1) / 2) * SPACING
    zs = (np.arange(dimy) - (dimy - 1) / 2) * SPACING
    gx, gz = np.meshgrid(xs, zs)
    a = np.deg2rad(angle_deg)
    x = np.cos(a) * gx.ravel() + np.sin(a) * gz.ravel()
    z = -np.sin(a) * gx.ravel() + np.cos(a) * gz.ravel()
    particles = np.stack([x, np.full(x.size, 0.005), z, np.ones(x.size)], axis=1)
    camera = {"default_camera": {"pos": np.array([0.0, 1.0, 0.0]),
                                 "angle": np.array([0.0, -np.pi / 2, 0.0]),
                                 "width": 720, "height": 720}}
    config = {"ClothPos": [0, 0, 0], "ClothSize": [dimx, dimy],
              "ClothStiff": [2.0, 0.5, 1.0], "mass": 0.5, "camera_name": "default_camera",
              "camera_params": camera, "flip_mesh": 0}
    state = {"particle_pos": particles.astype(np.float32).ravel(),
             "particle_vel": np.zeros(3 * x.size, np.float32),
             "shape_pos": np.zeros(0, np.float32), "phase": np.zeros(x.size, np.int32),
             "camera_params": camera, "max_area": float(dimx * dimy * SPACING ** 2)}
    return config, state


@pytest.fixture
def make_start():
    """`flat_start`, for tests that build their own (config, state)."""
    return flat_start


@pytest.fixture
def cached_pickle(tmp_path):
    """A SoftGym `(configs, states)` pickle of two flat cloths (a square and a rectangle)."""
    import pickle

    starts = [flat_start(41, 41, 20.0), flat_start(45, 33, -30.0)]
    path = tmp_path / "cloth_fold_init_states.pkl"
    with open(path, "wb") as handle:
        pickle.dump(([c for c, _ in starts], [s for _, s in starts]), handle, protocol=4)
    return path


def task_start(task: str) -> tuple[dict, dict]:
    """The task's seed-0 cloth as SoftGym caches it: its size on their particle grid, its
    rotation about the vertical (square and rectangular tasks)."""
    from tasks import get_task

    cloth = get_task(task).plan("train", 0).cloth
    return flat_start(round(cloth.width_m / SPACING), round(cloth.height_m / SPACING),
                      float(cloth.rotation_deg))


@pytest.fixture
def make_task_start():
    """`task_start`, for tests that reset a ClothEnv on a task's flat cloth."""
    return task_start
