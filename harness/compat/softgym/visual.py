"""Deng et al.'s `utils.visual` camera helpers, through the harness camera.

Their pixel <-> world functions take SoftGym `camera_params`; here they convert through
`conversions` and `harness.camera.Camera`, which projects exactly as theirs for the
straight-down camera both use. `get_world_coord_from_pixel` keeps their transposed depth
reading (`depth[u, v]`), so a ported script computes what it computed on SoftGym; pass
`transposed=False` for the harness's reading.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from harness.compat.softgym.conversions import (
    camera_from_params,
    softgym_pixel_from_world,
    softgym_world_from_pixel,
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
