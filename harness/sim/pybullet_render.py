"""Rendering helpers for the PyBullet backend: camera matrices, depth, cloth texture.

Kept apart from the physics so the conversions between `harness.camera.Camera` and
OpenGL-style matrices live in one place and can be tested on their own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from harness.camera import Camera

GROUND_RGBA = (0.55, 0.55, 0.55, 1.0)  # neutral grey, distinct from every cloth palette


def view_matrix(camera: Camera) -> list[float]:
    """OpenGL view matrix (column-major, 16 floats) equal to `camera.world_to_camera`.

    OpenGL's camera looks down -z with y up, OpenCV's looks down +z with y down, so the
    OpenGL view is diag(1, -1, -1) applied to the OpenCV extrinsics.
    """
    gl_from_cv = np.diag([1.0, -1.0, -1.0, 1.0])
    m = gl_from_cv @ camera.world_to_camera
    return m.T.reshape(-1).tolist()


def projection_matrix(camera: Camera) -> list[float]:
    """OpenGL perspective projection (column-major) matching `camera.intrinsics`.

    Built from K directly (not from FOV) so a non-square image keeps square pixels and the
    principal point stays at the image centre, exactly as `Camera` assumes.

    TinyRenderer (bullet3 examples/TinyRenderer/our_gl.cpp, `triangle`) samples pixel i at
    window coordinate i, not at OpenGL's pixel centre i + 0.5, and PyBullet flips its rows
    into the image. Left alone, that draws everything +0.5 px in u and -0.5 px in v from
    `Camera.world_to_pixel` (whose pixel centres are at +0.5), so the principal point given
    to the renderer moves half a pixel the other way (tests/sim/test_pixel_centres.py).
    """
    k = camera.intrinsics
    w, h, n, f = camera.width, camera.height, camera.near, camera.far
    cx, cy = k[0, 2] - 0.5, k[1, 2] + 0.5  # TinyRenderer's sample points, see above
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 * k[0, 0] / w
    m[1, 1] = 2.0 * k[1, 1] / h
    m[0, 2] = 1.0 - 2.0 * cx / w
    m[1, 2] = 2.0 * cy / h - 1.0
    m[2, 2] = -(f + n) / (f - n)
    m[2, 3] = -2.0 * f * n / (f - n)
    m[3, 2] = -1.0
    return m.T.reshape(-1).tolist()


def metric_depth(depth_buffer: np.ndarray, camera: Camera) -> np.ndarray:
    """OpenGL's nonlinear [0, 1] depth buffer -> metres along the optical axis (float32)."""
    d = np.asarray(depth_buffer, dtype=np.float64)
    n, f = camera.near, camera.far
    return (f * n / (f - (f - n) * d)).astype(np.float32)


def cloth_texture(seed: int, size: int = 256) -> np.ndarray:
    """A seeded (size, size, 3) uint8 cloth pattern: a base hue with stripes and a checker.

    The pattern varies over the uv square, so a fold visibly changes the image, and colours
    stay away from the grey ground so the cloth is easy to see.
    """
    rng = np.random.default_rng(seed)
    base = rng.uniform(0.35, 0.95, size=3)
    base[rng.integers(3)] = rng.uniform(0.05, 0.3)  # keep the colour saturated, not grey
    accent = 1.0 - base * rng.uniform(0.4, 0.8)
    period = int(rng.integers(4, 10))
    angle = rng.uniform(0, np.pi)
    u, v = np.meshgrid(np.linspace(0, 1, size), np.linspace(0, 1, size))
    phase = (np.cos(angle) * u + np.sin(angle) * v) * period
    stripes = (np.floor(phase * 2) % 2).astype(bool)
    checker = ((np.floor(u * 2) + np.floor(v * 2)) % 2).astype(bool)
    img = np.where(stripes[..., None], accent, base)
    img = np.where(checker[..., None], img * 0.85, img)
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


def write_texture(seed: int, directory: Path) -> Path:
    path = Path(directory) / f"cloth_texture_{seed}.png"
    Image.fromarray(cloth_texture(seed)).save(path)
    return path
