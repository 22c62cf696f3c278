"""Pixels to world points, once, for every method.

Pick and place pixels are lifted through the depth image at that pixel (the visible
surface: cloth where the cloth is, the ground elsewhere), so every method, the oracle
included, acts through exactly the same conversion.
"""

from __future__ import annotations

import numpy as np

from harness.camera import Camera
from harness.sim.protocol import GripperMove
from harness.types import ARMS, Action


def pixel_to_surface(camera: Camera, depth: np.ndarray, pixel: tuple[float, float]) -> np.ndarray:
    """The world point seen at `pixel` (clamped into the image for the depth look-up)."""
    u = float(np.clip(pixel[0], 0.0, camera.width - 1e-6))
    v = float(np.clip(pixel[1], 0.0, camera.height - 1e-6))
    d = depth[int(v), int(u)]
    return camera.pixel_to_world(np.array([pixel[0], pixel[1]], dtype=np.float64), float(d))


def action_to_moves(action: Action, camera: Camera, depth: np.ndarray) -> list[GripperMove]:
    """World gripper moves for the arms that act, in the fixed order of `ARMS`."""
    moves = []
    for arm in ARMS:
        pp = action.arms().get(arm)
        if pp is None:
            continue
        pick = pixel_to_surface(camera, depth, pp.pick)
        place = pixel_to_surface(camera, depth, pp.place)
        moves.append(GripperMove(pick=tuple(map(float, pick)), place=tuple(map(float, place))))
    if not moves:
        raise ValueError("the action moves no arm; give at least one of: " + ", ".join(ARMS))
    return moves
