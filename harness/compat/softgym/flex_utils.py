"""Deng et al.'s `softgym.envs.flex_utils` helpers that their scripts import.

`rotate_particles` and `move_to_pos` act on the active scene through the `pyflex` shim, in
FleX's frame, as theirs do; `get_current_covered_area` is the cloth's covered area on the
ground. `set_square_scene`, `get_state`, `set_state` and `update_camera` are what their
generate_configs.py calls to make `configs/*.pkl` (square and rectangular cloths; their
`set_cloth3d_scene` garments have no harness counterpart). A state goes out on their
particle grid (`ClothSize`, resampled from the harness's coarser one, cached_states.py),
so the (config, state) pairs it writes load wherever theirs do, here and on SoftGym.
"""

from __future__ import annotations

from collections.abc import Mapping
from copy import deepcopy
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from harness.compat.softgym import pyflex
from harness.compat.softgym.cached_states import (
    SoftGymStart,
    cloth_size,
    particle_grid,
    resample,
)
from harness.compat.softgym.conversions import (
    CAMERA_NAME,
    FLEX_REST_HEIGHT,
    PARTICLE_RADIUS,
    scene_camera,
    sim_to_flex,
)
from harness.compat.softgym.scene import Scene, active_scene, default_preset


def rotate_particles(angle: list[float]) -> None:
    """Rotate the cloth about its centre by Euler angles `angle` (degrees, "zyx" order
    applied to FleX axes); `[0, a, 0]` turns it by `a` about the vertical."""
    pos = np.asarray(pyflex.get_positions(), dtype=np.float64).reshape(-1, 4)
    centre = pos[:, :3].mean(axis=0)
    pos[:, :3] = Rotation.from_euler("zyx", angle, degrees=True).apply(pos[:, :3] - centre) \
        + centre
    pyflex.set_positions(pos)


def move_to_pos(new_pos: list[float]) -> None:
    """Move the cloth so that its centre is at `new_pos` (FleX frame)."""
    pos = np.asarray(pyflex.get_positions(), dtype=np.float64).reshape(-1, 4)
    pos[:, :3] += np.asarray(new_pos, dtype=np.float64) - pos[:, :3].mean(axis=0)
    pyflex.set_positions(pos)


def get_current_covered_area(cloth_particle_radius: float = PARTICLE_RADIUS,
                             pos: np.ndarray | None = None) -> float:
    """Ground area (m^2) covered by the particles, each a square of side twice
    `cloth_particle_radius`, rasterised at that radius; without `pos`, the active
    scene's cloth on their particle grid (ours is coarser, and would leave gaps)."""
    p = np.asarray(_their_particles() if pos is None else pos).reshape(-1, 4)[:, [0, 2]]
    cell = float(cloth_particle_radius)
    lo = np.floor((p - cell) / cell).astype(int)
    hi = np.floor((p + cell) / cell).astype(int)
    cells = {(i, j) for (a, b), (c, d) in zip(lo, hi, strict=True)
             for i in range(a, c) for j in range(b, d)}
    return len(cells) * cell * cell


def flat_state(config: Mapping[str, Any]) -> dict[str, Any]:
    """A flat cloth of `config["ClothSize"]` particles, PARTICLE_RADIUS apart, centred on
    the origin at FleX's resting height: what FleX's square scene holds once it fell."""
    dimx, dimy = cloth_size(config)
    xs = (np.arange(dimx) - (dimx - 1) / 2.0) * PARTICLE_RADIUS
    zs = (np.arange(dimy) - (dimy - 1) / 2.0) * PARTICLE_RADIUS
    gx, gz = np.meshgrid(xs, zs)
    particles = np.stack([gx.ravel(), np.full(gx.size, FLEX_REST_HEIGHT), gz.ravel(),
                          np.ones(gx.size)], axis=1).astype(np.float32)
    return {"particle_pos": particles.ravel(), "camera_params": config.get("camera_params")}


def set_square_scene(config: Mapping[str, Any], state: Mapping[str, Any] | None = None
                     ) -> None:
    """A square or rectangular cloth scene of `config`, at `state` if given, else flat;
    loaded into the active scene, or a new one on the preset `pyflex.init` named."""
    try:
        scene = active_scene()
    except RuntimeError:
        scene = Scene(default_preset())
    scene.load(SoftGymStart(config, state if state is not None else flat_state(config)))


def update_camera(camera_params: Mapping[str, Any], camera_name: str = CAMERA_NAME) -> None:
    """The active scene renders with `camera_params[camera_name]` (straight down, or the
    harness's camera with a warning: conversions.scene_camera)."""
    scene = active_scene()
    scene.camera = scene_camera({CAMERA_NAME: camera_params[camera_name]}, scene.image_size)


def _their_particles() -> np.ndarray:
    """(dimx * dimy, 4) float32 particles of the active scene on their grid (`ClothSize`,
    resampled from ours), with FleX's inverse mass."""
    scene = active_scene()
    dimx, dimy = scene.config["source_ClothSize"]
    ny, nx = scene.mesh.metadata["grid_shape"]
    grid = scene.flex_positions().reshape(ny, nx, 3)
    particles = np.ones((dimx * dimy, 4), np.float32)
    particles[:, :3] = resample(grid, (dimy, dimx))
    particles[:, 3] = dimx * dimy / float(scene.config.get("mass", 0.5))
    return particles


def get_state(camera_params: Mapping[str, Any]) -> dict[str, Any]:
    """Their state dict of the active scene, on their particle grid (`ClothSize`)."""
    particles = _their_particles()
    n = len(particles)
    return {"particle_pos": particles.ravel(),
            "particle_vel": np.zeros(3 * n, np.float32),
            "shape_pos": np.zeros(0, np.float32), "phase": np.zeros(n, np.int32),
            "camera_params": deepcopy(dict(camera_params))}


def set_state(state_dict: Mapping[str, Any]) -> None:
    """The active scene's cloth at `state_dict["particle_pos"]`, on their grid or ours."""
    scene = active_scene()
    n = np.asarray(state_dict["particle_pos"]).size // 4
    if n == scene.mesh.num_vertices:
        scene.set_particle_pos(state_dict["particle_pos"])
    else:
        config = {"ClothSize": scene.config["source_ClothSize"]}
        grid = sim_to_flex(particle_grid(config, state_dict))
        ny, nx = scene.mesh.metadata["grid_shape"]
        flex = resample(grid, (ny, nx))
        scene.set_particle_pos(np.column_stack([flex, np.ones(len(flex))]).ravel())
    if state_dict.get("camera_params"):
        update_camera(state_dict["camera_params"])
