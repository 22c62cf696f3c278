"""Flat garment outlines in normalised coordinates, with their 8 named keypoints.

Pure 2D geometry, no meshing: `garments.py` scales an outline to (width, height),
resamples it to the target edge length and triangulates it. Every outline here has its
bounding box exactly [-0.5, 0.5]^2 so that scaling by (width, height) gives a garment of
exactly that extent, in the canonical pose: flat, centred at the origin, neckline or
waistband at +y, image-left = world -x. Polygons are counter-clockwise seen from +z.

Keypoint numbering (why it is what it is). The oracle folds by keypoint id (Deng et al.;
docs/protocol.md), so the ids are chosen to make the protocol's folds meaningful:

- T-shirt: sleeves fold 2->3 (left) and 5->4 (right), then the hem folds up 6->0, 7->1.
  0/1 are the left/right shoulder points, directly above the hem corners 6/7, so 6->0
  and 7->1 fold the body in half along y. 2/5 are the sleeve tips (cuff midpoints, the
  leftmost/rightmost points). 3/4 are interior points near the centre line (x = -/+0.08
  of the width), at the height of the sleeve tips, so that a sleeve tip placed on its
  point folds the sleeve along a vertical line just outside the body's side seam.
- Trousers, skirt and top share one scheme (all are folded left-right, then top-bottom):
  0-3 along the top edge (waistband, or armpits and straps) from left to right, 4-7 along
  the hem in the same order; 0/3 and 4/7 are the outer corners. Trousers: 5/6 are the
  inner hem corners of the legs and 1/2 the waistband points directly above them; skirt
  and top: 1/2 and 5/6 are the middles of each half of the top edge and of the hem.
  So "left over right" is 0->3 with 4->7 (a fold about the vertical centre line, which
  also carries 1 onto 2 and 5 onto 6), and "waist to hem" on the stacked right half is
  2->6, a (near-)vertical fold. "Right over left" is the mirror: 3->0, 7->4, then 1->5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Outline:
    """A closed garment outline in normalised coordinates.

    Attributes:
        points: (P, 2) polygon vertices, counter-clockwise, bounding box [-0.5, 0.5]^2.
        fixed: (P,) bool; True for corners and keypoints, which resampling keeps exactly.
            Other points only shape curves (necklines, armholes, hems) and may be moved
            along the outline when it is resampled to the mesh's edge length.
        keypoints: (8, 2) keypoint positions; each is a fixed outline vertex or a point
            strictly inside the polygon (T-shirt 3/4), which becomes a mesh vertex too.
        keypoint_names: 8 names, in keypoint-id order.
    """

    points: np.ndarray
    fixed: np.ndarray
    keypoints: np.ndarray
    keypoint_names: tuple[str, ...]


class _Builder:
    """Collects outline points in order, marking which ones resampling must keep."""

    def __init__(self) -> None:
        self.points: list[tuple[float, float]] = []
        self.fixed: list[bool] = []

    def corner(self, x: float, y: float) -> None:
        self.points.append((x, y))
        self.fixed.append(True)

    def curve(self, xs: np.ndarray, ys: np.ndarray) -> None:
        """Interior points of a curve (its end points are added as corners)."""
        for x, y in zip(xs, ys, strict=True):
            self.points.append((float(x), float(y)))
            self.fixed.append(False)

    def build(self, keypoints: list[tuple[float, float]], names: tuple[str, ...]) -> Outline:
        return Outline(points=np.array(self.points, dtype=np.float64),
                       fixed=np.array(self.fixed, dtype=bool),
                       keypoints=np.array(keypoints, dtype=np.float64),
                       keypoint_names=names)


def _arc(cx: float, cy: float, rx: float, ry: float, t0: float, t1: float,
         n: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Interior sample points of an elliptic arc from angle t0 to t1 (end points excluded)."""
    t = np.linspace(t0, t1, n + 1)[1:-1]
    return cx + rx * np.cos(t), cy + ry * np.sin(t)


TSHIRT_KEYPOINT_NAMES = (
    "left_shoulder", "right_shoulder", "left_sleeve_tip", "left_centre",
    "right_centre", "right_sleeve_tip", "left_hem", "right_hem",
)
BOTTOMS_KEYPOINT_NAMES = (
    "left_waist_outer", "left_waist_inner", "right_waist_inner", "right_waist_outer",
    "left_hem_outer", "left_hem_inner", "right_hem_inner", "right_hem_outer",
)
SKIRT_KEYPOINT_NAMES = (
    "waist_left", "waist_left_middle", "waist_right_middle", "waist_right",
    "hem_left", "hem_left_middle", "hem_right_middle", "hem_right",
)
TOP_KEYPOINT_NAMES = (
    "left_armpit", "left_strap", "right_strap", "right_armpit",
    "hem_left", "hem_left_middle", "hem_right_middle", "hem_right",
)


def tshirt_outline() -> Outline:
    """Short-sleeved T-shirt: body 0.54 wide, sleeves sloping down to vertical cuffs."""
    body, neck_half, neck_depth = 0.27, 0.1, 0.1
    shoulder_y, armpit_y = 0.45, 0.15
    cuff_top, cuff_bottom = 0.26, 0.07
    tip_y = 0.5 * (cuff_top + cuff_bottom)
    centre_x = 0.08  # 3/4: the fold line (0.5 + 0.08) / 2 = 0.29 lies just outside the seam
    b = _Builder()
    b.corner(-body, -0.5)  # 6 left hem
    b.corner(body, -0.5)  # 7 right hem
    b.corner(body, armpit_y)
    b.corner(0.5, cuff_bottom)
    b.corner(0.5, tip_y)  # 5 right sleeve tip
    b.corner(0.5, cuff_top)
    b.corner(body, shoulder_y)  # 1 right shoulder
    b.corner(neck_half, 0.5)
    b.curve(*_arc(0.0, 0.5, neck_half, neck_depth, 0.0, -np.pi))  # front neckline
    b.corner(-neck_half, 0.5)
    b.corner(-body, shoulder_y)  # 0 left shoulder
    b.corner(-0.5, cuff_top)
    b.corner(-0.5, tip_y)  # 2 left sleeve tip
    b.corner(-0.5, cuff_bottom)
    b.corner(-body, armpit_y)
    keypoints = [(-body, shoulder_y), (body, shoulder_y), (-0.5, tip_y), (-centre_x, tip_y),
                 (centre_x, tip_y), (0.5, tip_y), (-body, -0.5), (body, -0.5)]
    return b.build(keypoints, TSHIRT_KEYPOINT_NAMES)


def trousers_outline() -> Outline:
    """Long trousers: waistband across the top, hips at the widest, legs tapering."""
    waist, hip, hip_y = 0.46, 0.5, 0.1
    hem_outer, hem_inner, crotch_y = 0.45, 0.1, 0.15
    b = _Builder()
    b.corner(-hem_outer, -0.5)  # 4 left hem outer
    b.corner(-hem_inner, -0.5)  # 5 left hem inner
    b.corner(0.0, crotch_y)
    b.corner(hem_inner, -0.5)  # 6 right hem inner
    b.corner(hem_outer, -0.5)  # 7 right hem outer
    b.corner(hip, hip_y)
    b.corner(waist, 0.5)  # 3 right waist outer
    b.corner(hem_inner, 0.5)  # 2 right waist inner
    b.corner(-hem_inner, 0.5)  # 1 left waist inner
    b.corner(-waist, 0.5)  # 0 left waist outer
    b.corner(-hip, hip_y)
    keypoints = [(-waist, 0.5), (-hem_inner, 0.5), (hem_inner, 0.5), (waist, 0.5),
                 (-hem_outer, -0.5), (-hem_inner, -0.5), (hem_inner, -0.5), (hem_outer, -0.5)]
    return b.build(keypoints, BOTTOMS_KEYPOINT_NAMES)


def skirt_outline() -> Outline:
    """A-line skirt: narrow straight waistband, flared hem curving slightly down."""
    waist, sag = 0.3, 0.06

    def hem_y(x: float) -> float:
        return -0.5 + sag * (x / 0.5) ** 2

    b = _Builder()
    b.corner(-0.5, hem_y(-0.5))  # 4 hem left
    b.curve(np.array([-0.375]), np.array([hem_y(-0.375)]))
    b.corner(-0.25, hem_y(-0.25))  # 5 hem left middle
    b.curve(np.array([-0.125, 0.0, 0.125]), np.array([hem_y(-0.125), -0.5, hem_y(0.125)]))
    b.corner(0.25, hem_y(0.25))  # 6 hem right middle
    b.curve(np.array([0.375]), np.array([hem_y(0.375)]))
    b.corner(0.5, hem_y(0.5))  # 7 hem right
    b.corner(waist, 0.5)  # 3 waist right
    b.corner(waist / 2, 0.5)  # 2 waist right middle
    b.corner(-waist / 2, 0.5)  # 1 waist left middle
    b.corner(-waist, 0.5)  # 0 waist left
    keypoints = [(-waist, 0.5), (-waist / 2, 0.5), (waist / 2, 0.5), (waist, 0.5),
                 (-0.5, hem_y(-0.5)), (-0.25, hem_y(-0.25)), (0.25, hem_y(0.25)),
                 (0.5, hem_y(0.5))]
    return b.build(keypoints, SKIRT_KEYPOINT_NAMES)


def top_outline() -> Outline:
    """Sleeveless top: straps over scooped armholes, a round neckline, a straight hem."""
    hem, armpit_y = 0.46, 0.15
    strap_outer, strap_inner, neck_depth = 0.3, 0.15, 0.25
    strap_mid = 0.5 * (strap_outer + strap_inner)
    hole_rx, hole_ry = 0.5 - strap_outer, 0.5 - armpit_y
    b = _Builder()
    b.corner(-hem, -0.5)  # 4 hem left
    b.corner(-hem / 2, -0.5)  # 5 hem left middle
    b.corner(hem / 2, -0.5)  # 6 hem right middle
    b.corner(hem, -0.5)  # 7 hem right
    b.corner(0.5, armpit_y)  # 3 right armpit
    b.curve(*_arc(0.5, 0.5, hole_rx, hole_ry, -np.pi / 2, -np.pi))  # right armhole
    b.corner(strap_outer, 0.5)
    b.corner(strap_mid, 0.5)  # 2 right strap
    b.corner(strap_inner, 0.5)
    b.curve(*_arc(0.0, 0.5, strap_inner, neck_depth, 0.0, -np.pi))  # neckline
    b.corner(-strap_inner, 0.5)
    b.corner(-strap_mid, 0.5)  # 1 left strap
    b.corner(-strap_outer, 0.5)
    b.curve(*_arc(-0.5, 0.5, hole_rx, hole_ry, 0.0, -np.pi / 2))  # left armhole
    b.corner(-0.5, armpit_y)  # 0 left armpit
    keypoints = [(-0.5, armpit_y), (-strap_mid, 0.5), (strap_mid, 0.5), (0.5, armpit_y),
                 (-hem, -0.5), (-hem / 2, -0.5), (hem / 2, -0.5), (hem, -0.5)]
    return b.build(keypoints, TOP_KEYPOINT_NAMES)


GARMENT_OUTLINES = {
    "tshirt": tshirt_outline,
    "trousers": trousers_outline,
    "skirt": skirt_outline,
    "top": top_outline,
}
