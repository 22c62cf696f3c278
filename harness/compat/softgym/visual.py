"""Deng et al.'s `utils.visual` helpers (language_deformable: utils/visual.py), through
the harness camera.

Their pixel <-> world functions take SoftGym `camera_params`; here they convert through
`conversions` and `harness.camera.Camera`, which projects exactly as theirs for the
straight-down camera both use. `get_world_coord_from_pixel` keeps their transposed depth
reading (`depth[u, v]`), so a ported script computes what it computed on SoftGym; pass
`transposed=False` for the harness's reading. `get_world_coords_from_pixels` keeps their
pixel grid (integer indices, where `harness.camera` puts pixel centres at + 0.5), for the
same reason. `nearest_to_mask` is their agent's snap of a pick onto the cloth
(Policy/agent.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from harness.compat.softgym.conversions import (
    FLEX_TO_WORLD,
    camera_from_params,
    softgym_pixel_from_world,
    softgym_world_from_pixel,
    world_to_flex,
)


def get_pixel_coord_from_world(coord: np.ndarray, rgb_shape: tuple[int, int],
                               camera_params: Mapping[str, Any]) -> np.ndarray:
    """(u, v) of a FleX point in an image of `rgb_shape` = (height, width)."""
    camera = camera_from_params(camera_params, int(rgb_shape[0]))
    return softgym_pixel_from_world(np.asarray(coord, dtype=np.float64), camera)


def get_world_coord_from_pixel(pixel: np.ndarray, depth: np.ndarray,
                               camera_params: Mapping[str, Any],
                               transposed: bool = True) -> np.ndarray:
    """The FleX point seen at `pixel` of a metric `depth` image."""
    camera = camera_from_params(camera_params, int(depth.shape[0]))
    return softgym_world_from_pixel(pixel, depth, camera, transposed=transposed)


def action_viz(img: np.ndarray, pick: np.ndarray, place: np.ndarray) -> np.ndarray:
    """The image with a circle at the pick and a line to the place (in place, as theirs)."""
    picture = Image.fromarray(np.ascontiguousarray(img))
    draw = ImageDraw.Draw(picture)
    (pu, pv), (qu, qv) = (float(pick[0]), float(pick[1])), (float(place[0]), float(place[1]))
    draw.ellipse([pu - 3, pv - 3, pu + 3, pv + 3], outline=(0, 0, 0), width=2)
    draw.line([pu, pv, qu, qv], fill=(0, 0, 0), width=2)
    img[...] = np.asarray(picture)
    return img


def get_matrix_world_to_camera(camera_params: Mapping[str, Any]) -> np.ndarray:
    """4x4 from FleX world coordinates to their camera frame (x right, y down, z along the
    view: the harness camera's OpenCV frame), for a straight-down camera."""
    camera = camera_from_params(camera_params, 720)  # the matrix does not depend on size
    flex_to_world = np.eye(4)
    flex_to_world[:3, :3] = FLEX_TO_WORLD
    return camera.world_to_camera @ flex_to_world


def get_world_coords_from_pixels(depth: np.ndarray, camera_params: Mapping[str, Any]
                                 ) -> np.ndarray:
    """(H, W, 4) homogeneous FleX points seen at every pixel of a metric `depth` image, at
    their pixel grid (u = column index, v = row index, `depth[v, u]`)."""
    d = np.asarray(depth, dtype=np.float64)
    height, width = d.shape
    camera = camera_from_params(camera_params, height)
    if width != height:
        camera = replace(camera, width=width)
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    world = camera.pixel_to_world(np.stack([u, v], axis=-1), d)
    flex = world_to_flex(world)
    return np.concatenate([flex, np.ones((height, width, 1))], axis=-1)


def nearest_to_mask(u: float, v: float, depth: np.ndarray) -> np.ndarray:
    """The (row, col) index of the nonzero pixel of `depth` (a mask or masked depth)
    nearest to (u, v) given as (row, col), as theirs (their agent passes an argmax's
    (row, col) and swaps the result into (u, v)); a one-line ValueError where nothing is
    nonzero (theirs fails on an empty argmin)."""
    idx = np.argwhere(np.asarray(depth))
    if not len(idx):
        raise ValueError("nearest_to_mask: the mask has no cloth pixel (is the cloth in "
                         "view, and its depth <= 0.996?)")
    return idx[((idx - np.array([u, v])) ** 2).sum(axis=1).argmin()]
