"""Image-frame labels of the 3x3 cloth keypoints after a rotation.

Conventions (docs/architecture.md, "Conventions"): world z-up, the camera looks straight
down, image up = world +y, image right = world +x, and a positive rotation is
counter-clockwise seen from above.
Canonical keypoint `row*3+col` sits at normalised position (x, y) = (col-1, 1-row): 0 is
top-left, 2 top-right, 6 bottom-left, 8 bottom-right, 1/3/5/7 the up/left/right/down edge
midpoints, 4 the centre.

Why relabel: instructions name places as a person sees them in the image ("the upper left
corner"). After rotating the cloth by more than 45 degrees, the canonical top-left corner is
no longer the upper-left one in the image. The label of a keypoint is therefore the label of
the image position it is closest to after snapping the rotation to the nearest quarter turn.
Ties (exactly +-45 degrees) go towards zero turns, which is Deng et al.'s rule for the
rectangle: `mode = int(|a| > 45) + int(a < -45)`, mode 0 for -45..45, mode 1 for 45..90 and
mode 2 for -90..-45. Squares (0..40 deg) and garments (-40..40 deg) never leave mode 0, so
their labels are the canonical ones.
"""

from __future__ import annotations

import math

CORNER_LABELS = ("top_left", "top_right", "bottom_left", "bottom_right")
EDGE_LABELS = ("up", "down", "left", "right")
OPPOSITE_EDGE = {"up": "down", "down": "up", "left": "right", "right": "left"}

#: Label of each image position on the 3x3 grid, keyed by normalised (x, y).
_POSITION_LABELS: dict[tuple[int, int], str] = {
    (-1, 1): "top_left",
    (0, 1): "up",
    (1, 1): "top_right",
    (-1, 0): "left",
    (0, 0): "center",
    (1, 0): "right",
    (-1, -1): "bottom_left",
    (0, -1): "down",
    (1, -1): "bottom_right",
}

#: Image direction of each edge label (unit vector in world x/y).
EDGE_DIRECTIONS: dict[str, tuple[int, int]] = {
    "up": (0, 1),
    "down": (0, -1),
    "left": (-1, 0),
    "right": (1, 0),
}


def canonical_position(keypoint: int) -> tuple[int, int]:
    """Normalised (x, y) of a grid keypoint on the unrotated cloth."""
    if not 0 <= keypoint <= 8:
        raise ValueError(f"grid keypoint {keypoint!r} out of range; valid: 0..8")
    row, col = divmod(keypoint, 3)
    return col - 1, 1 - row


def quarter_turns(rotation_deg: float) -> int:
    """The rotation snapped to quarter turns in {-1, 0, 1, 2}; ties towards zero turns."""
    a = math.remainder(rotation_deg, 360.0)  # in [-180, 180]
    k = 0
    if abs(a) > 45.0:
        k = 1 if a > 0 else -1
    if abs(a) > 135.0:
        k = 2
    return k


def rectangle_mode(rotation_deg: float) -> int:
    """Deng et al.'s angle mode (index into StraightFold's `act_templates`).

    0: -45..45 deg, 1: 45..135 (counter-clockwise, canonical top edge now on the left),
    2: -135..-45 (clockwise, canonical top edge now on the right). The protocol has no table
    for a cloth turned upside down (|angle| > 135).
    """
    k = quarter_turns(rotation_deg)
    if k == 2:
        raise ValueError(
            f"rotation {rotation_deg!r} deg has no protocol angle mode; valid: -135..135"
        )
    return {0: 0, 1: 1, -1: 2}[k]


def _rotate_quarter(pos: tuple[int, int], k: int) -> tuple[int, int]:
    x, y = pos
    for _ in range(k % 4):
        x, y = -y, x  # 90 degrees counter-clockwise
    return x, y


def grid_image_labels(rotation_deg: float) -> dict[int, str]:
    """Image-frame label of every grid keypoint (0..8) for a cloth rotated by `rotation_deg`.

    Corners get "top_left"/"top_right"/"bottom_left"/"bottom_right", edge midpoints
    "up"/"down"/"left"/"right", keypoint 4 "center".
    """
    k = quarter_turns(rotation_deg)
    return {kp: _POSITION_LABELS[_rotate_quarter(canonical_position(kp), k)] for kp in range(9)}


def grid_keypoint_for(rotation_deg: float) -> dict[str, int]:
    """Inverse of `grid_image_labels`: image-frame label -> keypoint id."""
    return {label: kp for kp, label in grid_image_labels(rotation_deg).items()}


def edge_keypoints(rotation_deg: float, edge: str) -> tuple[int, int, int]:
    """The three keypoints on the image-frame edge `edge`, in canonical id order."""
    if edge not in EDGE_DIRECTIONS:
        raise ValueError(f"unknown edge {edge!r}; valid: {', '.join(EDGE_LABELS)}")
    dx, dy = EDGE_DIRECTIONS[edge]
    k = quarter_turns(rotation_deg)
    on_edge = []
    for kp in range(9):
        x, y = _rotate_quarter(canonical_position(kp), k)
        if x * dx + y * dy == 1:
            on_edge.append(kp)
    return tuple(on_edge)  # type: ignore[return-value]
