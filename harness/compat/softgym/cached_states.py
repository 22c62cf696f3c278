"""SoftGym's cached cloth configurations and states as harness initial cloths.

SoftGym caches its initial states as a pickle of `(configs, states)`; Deng et al. as a
dict `{"configs": [...], "states": [...], "keypoints": [...]}` (garments only). For a flat
(square or rectangular) cloth, a config gives the particle grid (`ClothSize` = [dimx,
dimy], particles `PARTICLE_RADIUS` apart, index row * dimx + col) and a state the particle
positions (`particle_pos`, N x 4 in FleX's y-up frame).

The harness simulates a coarser grid (the sim preset's `vertices_per_side`), so a state
is resampled: each harness vertex takes the bilinear interpolation of the SoftGym
particles around its place in the grid. Both grids number rows from the top-left (FleX
row 0 is at min z, which is harness max y), so the corners and the 3x3 keypoints keep
their meaning. The harness cloth is built flat at its rest shape (SoftGym's spacing),
then put at the resampled positions and settled.

CLOTH3D garments (configs without `ClothSize`) have no harness counterpart: their meshes
are not part of the harness (docs/softgym.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.compat.softgym.conversions import PARTICLE_RADIUS, particles_to_world
from harness.sim.config import SimConfig
from harness.sim.garments import grid_mesh
from harness.sim.mesh import ClothMesh
from harness.util.safe_pickle import load as safe_load


@dataclass(frozen=True)
class SoftGymStart:
    """One cached start: SoftGym's config and state dicts, as stored."""

    config: Mapping[str, Any]
    state: Mapping[str, Any]


def load_cached_states(path: str | Path) -> list[SoftGymStart]:
    """The starts of a SoftGym `(configs, states)` pickle or a Deng `{"configs",
    "states"}` pickle, in file order; a one-line ValueError for anything else. The pickle
    may hold only NumPy arrays, dtypes, scalars and built-in containers (safe_pickle.py)."""
    data = safe_load(path, holds="a SoftGym cache of initial states")
    return starts_from(data, str(path))


def starts_from(data: Any, where: str = "cached states") -> list[SoftGymStart]:
    """The starts of an already loaded cached-states object (see `load_cached_states`)."""
    if isinstance(data, Mapping) and "configs" in data and "states" in data:
        configs, states = data["configs"], data["states"]
    elif isinstance(data, (tuple, list)) and len(data) == 2:
        configs, states = data
    else:
        raise ValueError(f"{where} is not a SoftGym cache; valid: a (configs, states) pair or "
                         "a dict with 'configs' and 'states'")
    if len(configs) != len(states):
        raise ValueError(f"{where} has {len(configs)} configs but {len(states)} states")
    return [SoftGymStart(c, s) for c, s in zip(configs, states, strict=True)]


def cloth_size(config: Mapping[str, Any]) -> tuple[int, int]:
    """(dimx, dimy) particles of a flat-cloth config; ValueError for other configs."""
    size = config.get("ClothSize")
    if size is None:
        raise ValueError("config has no 'ClothSize': only flat (square and rectangular) cloth "
                         "configs are supported, not CLOTH3D garments")
    dimx, dimy = (int(v) for v in size)
    if dimx < 2 or dimy < 2:
        raise ValueError(f"ClothSize {list(size)} is too small; valid: at least [2, 2]")
    return dimx, dimy


def particle_grid(config: Mapping[str, Any], state: Mapping[str, Any]) -> np.ndarray:
    """(dimy, dimx, 3) harness positions of the state's particles, row-major."""
    dimx, dimy = cloth_size(config)
    if "particle_pos" not in state:
        raise ValueError("state has no 'particle_pos'; a SoftGym state holds the particle "
                         "positions as N x 4 (x, y, z, inverse mass)")
    x = particles_to_world(state["particle_pos"])
    if len(x) != dimx * dimy:
        raise ValueError(f"state has {len(x)} particles but ClothSize {[dimx, dimy]} needs "
                         f"{dimx * dimy}")
    return x.reshape(dimy, dimx, 3)


def rest_mesh(config: Mapping[str, Any], sim: SimConfig) -> ClothMesh:
    """The harness grid cloth of a config, flat and centred: SoftGym's extent (particle
    centres `PARTICLE_RADIUS` apart) at the preset's resolution."""
    dimx, dimy = cloth_size(config)
    kind = "square" if dimx == dimy else "rectangle"
    return grid_mesh(kind, (dimx - 1) * PARTICLE_RADIUS, (dimy - 1) * PARTICLE_RADIUS,
                     min(sim.vertices_per_side, max(dimx, dimy)))


def resample(grid: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(ny * nx, 3) bilinear samples of a (rows, cols, 3) grid at an (ny, nx) grid of the
    same corners, row-major."""
    rows, cols = grid.shape[:2]
    ny, nx = shape
    r = np.linspace(0.0, rows - 1, ny)
    c = np.linspace(0.0, cols - 1, nx)
    r0 = np.minimum(np.floor(r).astype(int), rows - 2)
    c0 = np.minimum(np.floor(c).astype(int), cols - 2)
    fr = (r - r0)[:, None, None]
    fc = (c - c0)[None, :, None]
    a = grid[r0][:, c0]
    b = grid[r0][:, c0 + 1]
    d = grid[r0 + 1][:, c0]
    e = grid[r0 + 1][:, c0 + 1]
    out = (1 - fr) * ((1 - fc) * a + fc * b) + fr * ((1 - fc) * d + fc * e)
    return out.reshape(-1, 3)


def start_positions(start: SoftGymStart, sim: SimConfig) -> tuple[ClothMesh, np.ndarray]:
    """The rest mesh of a start and its positions on that mesh (harness frame), with every
    vertex at least the collision margin above the ground."""
    mesh = rest_mesh(start.config, sim)
    positions = resample(particle_grid(start.config, start.state), mesh.metadata["grid_shape"])
    positions[:, 2] = np.maximum(positions[:, 2], sim.collision_margin)
    return mesh, positions
