"""A pinhole camera looking straight down, and the pixel <-> world conversions.

Conventions (shared with every renderer): pixels (u = column, v = row) from the top-left;
the camera frame is OpenCV's (x right, y down, z forward). Looking straight down from
height h above the origin, image right is world +x and image up is world +y, so direction
words like "top left" in an instruction mean world (-x, +y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Camera:
    width: int = 224
    height: int = 224
    fov_deg: float = 45.0  # vertical field of view
    eye_height: float = 1.0  # metres above the ground plane, looking at the origin (Deng's)
    near: float = 0.01
    far: float = 2.0

    @property
    def focal_px(self) -> float:
        return 0.5 * self.height / np.tan(np.deg2rad(self.fov_deg) / 2.0)

    @property
    def intrinsics(self) -> np.ndarray:
        """3x3 K matrix; the principal point is the image centre (pixel centres at +0.5)."""
        f = self.focal_px
        return np.array([[f, 0.0, self.width / 2.0], [0.0, f, self.height / 2.0], [0, 0, 1.0]])

    @property
    def world_to_camera(self) -> np.ndarray:
        """4x4 extrinsics: world (z-up) to OpenCV camera frame."""
        rot = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
        t = -rot @ np.array([0.0, 0.0, self.eye_height])
        m = np.eye(4)
        m[:3, :3] = rot
        m[:3, 3] = t
        return m

    @property
    def camera_to_world(self) -> np.ndarray:
        return np.linalg.inv(self.world_to_camera)

    def world_to_pixel(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) world points -> (..., 2) float pixel coordinates (u, v)."""
        p = np.asarray(points, dtype=np.float64)
        cam = p @ self.world_to_camera[:3, :3].T + self.world_to_camera[:3, 3]
        uvw = cam @ self.intrinsics.T
        return uvw[..., :2] / uvw[..., 2:3]

    def pixel_to_world(self, pixels: np.ndarray, depth: np.ndarray | float) -> np.ndarray:
        """(..., 2) pixels (u, v) with metric depth along the optical axis -> world points.

        `depth` is either a depth value per pixel or a full (H, W) depth image to sample
        at the (rounded) pixel positions.
        """
        uv = np.asarray(pixels, dtype=np.float64)
        d = np.asarray(depth, dtype=np.float64)
        if d.ndim == 2 and d.shape == (self.height, self.width):
            cols = np.clip(np.floor(uv[..., 0]).astype(int), 0, self.width - 1)
            rows = np.clip(np.floor(uv[..., 1]).astype(int), 0, self.height - 1)
            d = d[rows, cols]
        k = self.intrinsics
        x = (uv[..., 0] - k[0, 2]) / k[0, 0] * d
        y = (uv[..., 1] - k[1, 2]) / k[1, 1] * d
        cam = np.stack([x, y, d], axis=-1)
        c2w = self.camera_to_world
        return cam @ c2w[:3, :3].T + c2w[:3, 3]

    def to_dict(self) -> dict:
        return {
            "width": self.width, "height": self.height, "fov_deg": self.fov_deg,
            "eye_height": self.eye_height, "near": self.near, "far": self.far,
        }
