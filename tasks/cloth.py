"""Randomised initial cloth configurations (the `ClothSetup` of a plan).

Ranges follow Deng et al.'s demo generation and cached configurations (docs/protocol.md):

* square: side U(0.28, 0.375) m (45-60 SoftGym particles of 6.25 mm), rotation U(0, 40) deg;
* rectangle: long side U(0.28, 0.375) m along the canonical x axis (width), short side
  = long * U(0.7, 0.9) along y (height), rotation U(-80, 80) deg. Width is the long side so
  that the unrotated rectangle is landscape in the image: Half's first fold (top corners
  0/2 onto bottom corners 6/8) then halves the short side along a long crease, and its last
  fold (midpoint 3 onto 5) halves the long side of the folded strip;
* garments at the sizes of Deng's CLOTH3D meshes at their scale (approximate, before
  settling), rotation U(-40, 40) deg: T-shirt width U(0.30, 0.50) m sleeve tip to sleeve
  tip, height = width * U(0.53, 0.92); trousers width U(0.22, 0.26) m across the
  waist-and-legs silhouette, height U(0.22, 0.38) m;
* the bimanual suite's skirt, width U(0.30, 0.40) m, height = width * U(0.75, 0.95), and
  sleeveless top, width U(0.28, 0.36) m, height = width * U(1.0, 1.25), rotated by the
  range its tasks pass (tasks/bimanual/suite.py);
* planar shift of the centre U(-0.02, 0.02) m per axis in the `train` split only: Deng's
  evaluation rotates the cached cloth but does not shift it.

Every cloth, at its largest size and rotation plus the shift, stays inside the default
camera's view (0.83 m across at the ground from 1.0 m; tests/harness/test_camera_view.py).

Draw order is fixed (size, rotation, then shift x and y in `train` only, appearance)
because it is part of what makes a seed reproduce the same episode.
"""

from __future__ import annotations

import random

from tasks.plan import ClothSetup
from tasks.registry import appearance_seed

SQUARE_SIDE_M = (0.28, 0.375)
RECTANGLE_LONG_SIDE_M = (0.28, 0.375)
RECTANGLE_RATIO = (0.7, 0.9)
TSHIRT_WIDTH_M = (0.30, 0.50)
TSHIRT_HEIGHT_RATIO = (0.53, 0.92)
TROUSERS_WIDTH_M = (0.22, 0.26)
TROUSERS_HEIGHT_M = (0.22, 0.38)
SKIRT_WIDTH_M, SKIRT_HEIGHT_RATIO = (0.30, 0.40), (0.75, 0.95)
TOP_WIDTH_M, TOP_HEIGHT_RATIO = (0.28, 0.36), (1.0, 1.25)
SHIFT_M = 0.02  # demonstrations only
SHIFTED_SPLITS = ("train",)

ROTATION_RANGE_DEG: dict[str, tuple[float, float]] = {
    "square": (0.0, 40.0),
    "rectangle": (-80.0, 80.0),
    "tshirt": (-40.0, 40.0),
    "trousers": (-40.0, 40.0),
}


def _size(rng: random.Random, kind: str) -> tuple[float, float]:
    if kind == "square":
        side = rng.uniform(*SQUARE_SIDE_M)
        return side, side
    if kind == "rectangle":
        long = rng.uniform(*RECTANGLE_LONG_SIDE_M)
        return long, long * rng.uniform(*RECTANGLE_RATIO)
    if kind == "tshirt":
        width = rng.uniform(*TSHIRT_WIDTH_M)
        return width, width * rng.uniform(*TSHIRT_HEIGHT_RATIO)
    if kind == "trousers":
        return rng.uniform(*TROUSERS_WIDTH_M), rng.uniform(*TROUSERS_HEIGHT_M)
    if kind in ("skirt", "top"):
        width = rng.uniform(*(SKIRT_WIDTH_M if kind == "skirt" else TOP_WIDTH_M))
        ratio = SKIRT_HEIGHT_RATIO if kind == "skirt" else TOP_HEIGHT_RATIO
        return width, width * rng.uniform(*ratio)
    raise ValueError(f"unknown cloth kind {kind!r}; valid kinds: "
                     f"{', '.join([*ROTATION_RANGE_DEG, 'skirt', 'top'])}")


def draw_cloth(rng: random.Random, kind: str, split: str,
               rotation_deg: tuple[float, float] | None = None) -> ClothSetup:
    """One initial configuration of `kind`, drawn from the episode stream `rng`; its
    rotation from `rotation_deg`, by default the kind's ROTATION_RANGE_DEG."""
    width, height = _size(rng, kind)
    rotation = rng.uniform(*(rotation_deg or ROTATION_RANGE_DEG[kind]))
    shift = ((rng.uniform(-SHIFT_M, SHIFT_M), rng.uniform(-SHIFT_M, SHIFT_M))
             if split in SHIFTED_SPLITS else (0.0, 0.0))
    return ClothSetup(
        kind=kind,
        width_m=width,
        height_m=height,
        rotation_deg=rotation,
        shift_m=shift,
        appearance_seed=appearance_seed(split, rng.randrange(2**30)),
    )
