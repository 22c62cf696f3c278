"""Deng et al.'s `softgym.envs.flex_utils` helpers that demo and eval scripts import.

`rotate_particles` and `move_to_pos` act on the active scene through the `pyflex` shim, in
FleX's frame, as theirs do; `get_current_covered_area` is the cloth's covered area on the
ground. The scene setters (`set_square_scene`, `set_cloth3d_scene`) are `ClothEnv.reset`'s
job here.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from harness.compat.softgym import pyflex
from harness.compat.softgym.conversions import PARTICLE_RADIUS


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
    `cloth_particle_radius`, rasterised at that radius."""
    p = np.asarray(pyflex.get_positions() if pos is None else pos).reshape(-1, 4)[:, [0, 2]]
    cell = float(cloth_particle_radius)
    lo = np.floor((p - cell) / cell).astype(int)
    hi = np.floor((p + cell) / cell).astype(int)
    cells = {(i, j) for (a, b), (c, d) in zip(lo, hi, strict=True)
             for i in range(a, c) for j in range(b, d)}
    return len(cells) * cell * cell
