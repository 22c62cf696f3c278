"""Image-frame relabelling, checked against rotated geometry and the protocol's tables."""

from __future__ import annotations

import math

import pytest

from tasks.frames import (
    CORNER_LABELS,
    EDGE_DIRECTIONS,
    OPPOSITE_EDGE,
    canonical_position,
    edge_keypoints,
    grid_image_labels,
    grid_keypoint_for,
    quarter_turns,
    rectangle_mode,
)
from tasks.protocol_data import task_protocol

CORNER_DIRECTIONS = {
    "top_left": (-1.0, 1.0),
    "top_right": (1.0, 1.0),
    "bottom_left": (-1.0, -1.0),
    "bottom_right": (1.0, -1.0),
}
CORNERS = (0, 2, 6, 8)
MIDPOINTS = (1, 3, 5, 7)


def rotated(kp: int, deg: float, width: float = 2.0, height: float = 2.0) -> tuple[float, float]:
    """World position of keypoint `kp` of a width x height cloth rotated CCW by `deg`."""
    x, y = canonical_position(kp)
    x, y = x * width / 2, y * height / 2
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return c * x - s * y, s * x + c * y


def dot(a: tuple[float, float], b: tuple[float, float]) -> float:
    return a[0] * b[0] + a[1] * b[1]


def angles(lo: float, hi: float, n: int = 321) -> list[float]:
    """Angles on a grid, skipping the ambiguous +-1 degree around odd multiples of 45."""
    out = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    return [a for a in out if abs((abs(a) % 90) - 45) > 1.0]


def test_quarter_turn_boundaries() -> None:
    assert quarter_turns(0) == 0
    assert quarter_turns(45) == 0 and quarter_turns(-45) == 0
    assert quarter_turns(45.001) == 1 and quarter_turns(-45.001) == -1
    assert quarter_turns(90) == 1 and quarter_turns(-90) == -1
    assert quarter_turns(180) == 2 and quarter_turns(-170) == 2
    assert quarter_turns(370) == 0


def test_rectangle_mode_is_dengs_formula() -> None:
    for i in range(-1350, 1351):
        a = i / 10
        assert rectangle_mode(a) == int(abs(a) > 45) + int(a < -45), a
    with pytest.raises(ValueError, match="rotation"):
        rectangle_mode(150)


def test_labels_match_rotated_geometry() -> None:
    for a in angles(-135, 135):
        labels = grid_image_labels(a)
        kp = grid_keypoint_for(a)
        assert sorted(labels) == list(range(9)) and kp["center"] == 4
        # corners: the one labelled L points most nearly along L's diagonal (unit cloth,
        # where "corner direction" is well defined whatever the rectangle's aspect)
        for name, d in CORNER_DIRECTIONS.items():
            best = max(CORNERS, key=lambda k, d=d: dot(rotated(k, a), d))
            assert kp[name] == best, (a, name)
        # edges: the midpoint labelled E has its edge's outward normal most nearly along E
        for name, d in EDGE_DIRECTIONS.items():
            best = max(MIDPOINTS, key=lambda k, d=d: dot(rotated(k, a), d))
            assert kp[name] == best, (a, name)


def test_edge_labels_follow_normals_not_heights() -> None:
    """Why edges are labelled by their normal: on a 1 x 0.7 rectangle turned 44 degrees the
    right midpoint is higher in the image than the top one, yet the top edge still faces up."""
    a = 44.0
    top, right = grid_keypoint_for(a)["up"], grid_keypoint_for(a)["right"]
    assert (top, right) == (1, 5)
    assert rotated(right, a, 1.0, 0.7)[1] > rotated(top, a, 1.0, 0.7)[1]


def test_squares_keep_canonical_labels_and_they_are_true_in_the_image() -> None:
    canonical = grid_image_labels(0)
    assert canonical == {
        0: "top_left", 1: "up", 2: "top_right", 3: "left", 4: "center",
        5: "right", 6: "bottom_left", 7: "down", 8: "bottom_right",
    }
    for a in angles(0, 40, 81):
        assert grid_image_labels(a) == canonical
        kp = grid_keypoint_for(a)
        x, y = rotated(kp["top_left"], a)
        assert x < 0 < y  # left of and above the centre in the image
        x, y = rotated(kp["bottom_right"], a)
        assert y < 0 < x


@pytest.mark.parametrize("key", ["CornerFold", "TriangleFold"])
def test_square_protocol_tables_are_canonical(key: str) -> None:
    table = task_protocol(key)["act_templates"]
    assert table == {c: grid_keypoint_for(20)[c] for c in CORNER_LABELS}


@pytest.mark.parametrize("angle", [0.0, 30.0, -30.0, 60.0, 80.0, -60.0, -80.0])
def test_half_protocol_tables_agree_with_geometry(angle: float) -> None:
    act = task_protocol("StraightFold")["act_templates"][rectangle_mode(angle)]
    labels = grid_image_labels(angle)
    for edge, value in act.items():
        if isinstance(value, int):
            assert labels[value] == edge, (angle, edge)
            continue
        opposite = act[OPPOSITE_EDGE[edge]]
        d = EDGE_DIRECTIONS[edge]
        for pick, place in zip(value, opposite, strict=True):
            assert pick in edge_keypoints(angle, edge) and pick in CORNERS
            # pick and place mirror each other across the crease: in the cloth's own frame
            # they share the coordinate along the crease and sit on opposite sides of it
            (px, py), (qx, qy) = canonical_position(pick), canonical_position(place)
            assert (px == qx and py == -qy) or (py == qy and px == -qx)
        # and the picked edge faces the named image direction, its target the opposite one
        mid = [rotated(k, angle) for k in value]
        centre = ((mid[0][0] + mid[1][0]) / 2, (mid[0][1] + mid[1][1]) / 2)
        assert dot(centre, d) > 0.69, (angle, edge)


def test_edge_keypoints() -> None:
    assert edge_keypoints(0, "up") == (0, 1, 2)
    assert edge_keypoints(60, "left") == (0, 1, 2)
    assert edge_keypoints(-60, "right") == (0, 1, 2)
    with pytest.raises(ValueError):
        edge_keypoints(0, "north")
