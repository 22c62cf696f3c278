"""Canonical coordinates of each cloth kind's keypoints, and their semantic locations.

A bimanual plan names its picks and places by keypoint id, as the unimanual plans do (the
oracle re-reads keypoints from the simulator, `harness/methods/oracle.py`). Its instruction
is annotated before anything is simulated, from where on the garment's template each arm
grasps and lets go. Those template points are the keypoints' canonical coordinates: the
outline's keypoint + 0.5 (`harness/sim/outlines.py`, every outline spans [-0.5, 0.5]^2;
`tasks.bimanual.canonical`), and for the 3x3 grid of a square or rectangle (col / 2,
1 - row / 2) with keypoint `row * 3 + col`, 0 = top-left. `tasks` may not import the
simulator side, so the numbers are written out here; tests/tasks/test_bimanual_tasks.py
checks them against `ClothMesh.nocs` of every kind's mesh.
"""

from __future__ import annotations

import functools

from tasks.bimanual.locations import PickerLocation, check_kind
from tasks.bimanual.semantic import picker_location

UV = tuple[float, float]

_GRID: tuple[UV, ...] = tuple((col / 2, 1.0 - row / 2) for row in range(3) for col in range(3))

KEYPOINT_UV: dict[str, tuple[UV, ...]] = {
    "square": _GRID,
    "rectangle": _GRID,
    # left/right shoulder, left sleeve tip, left/right centre, right sleeve tip, left/right hem
    "tshirt": ((0.23, 0.95), (0.77, 0.95), (0.0, 0.665), (0.42, 0.665), (0.58, 0.665),
               (1.0, 0.665), (0.23, 0.0), (0.77, 0.0)),
    # waist: left outer, left inner, right inner, right outer; hem: the same order
    "trousers": ((0.04, 1.0), (0.4, 1.0), (0.6, 1.0), (0.96, 1.0), (0.05, 0.0), (0.4, 0.0),
                 (0.6, 0.0), (0.95, 0.0)),
    # waist: left, left middle, right middle, right; hem: the same order
    "skirt": ((0.2, 1.0), (0.35, 1.0), (0.65, 1.0), (0.8, 1.0), (0.0, 0.06), (0.25, 0.015),
              (0.75, 0.015), (1.0, 0.06)),
    # left armpit, left strap, right strap, right armpit; hem: left, left middle, ...
    "top": ((0.0, 0.65), (0.275, 1.0), (0.725, 1.0), (1.0, 0.65), (0.04, 0.0), (0.27, 0.0),
            (0.73, 0.0), (0.96, 0.0)),
}


def keypoint_uv(kind: str, keypoint: int) -> UV:
    table = KEYPOINT_UV[check_kind(kind)]
    if not 0 <= keypoint < len(table):
        raise ValueError(f"keypoint {keypoint} out of range for {kind!r} "
                         f"(valid: 0..{len(table) - 1})")
    return table[keypoint]


def place_uv(kind: str, pick: int, target: int, gamma: float) -> UV:
    """The template point the oracle's place aims at: pick + gamma * (target - pick).

    The paper labels a place by the start mesh's vertex nearest the picker's final position
    (`tasks.bimanual.semantic.place_vertices`); at gamma 1 that is the target keypoint
    itself, and on a flat part of the garment it is the vertex at this template point.
    """
    (pu, pv), (tu, tv) = keypoint_uv(kind, pick), keypoint_uv(kind, target)
    return pu + gamma * (tu - pu), pv + gamma * (tv - pv)


@functools.cache
def uv_location(kind: str, uv: UV) -> PickerLocation:
    """The semantic location of one template point, by the official thresholds."""
    return picker_location(((uv[0], uv[1], 0.5),), (0,), kind)
