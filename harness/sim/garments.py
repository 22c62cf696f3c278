"""Procedural cloth meshes with named keypoints and NOCS coordinates.

Two families share one entry point, `make_cloth_mesh`:

- "square" / "rectangle": a regular grid (3x3 keypoint grid, `row*3+col`, 0 = top-left);
- "tshirt" / "trousers" / "skirt" / "top": a 2D outline from `outlines.py`, scaled to
  (width, height), resampled to the target edge length and triangulated by
  `harness.sim.polygon_mesher` (scipy's Delaunay, permissively licensed) into well-shaped
  triangles (min angle 30 deg where the outline allows it). 8 keypoints per garment; their
  numbering, and why, is documented in `harness.sim.outlines`.

`vertices_per_side` means the same for both families: the target edge length is
max(width, height) / (vertices_per_side - 1), so a garment and a grid cloth of the same
extent and resolution have comparable edge lengths (and so comparable physics time steps
and costs). Output is deterministic: the same arguments give identical arrays, because
the mesher uses no random numbers and a fixed number of iterations.
"""

from __future__ import annotations

import numpy as np

from harness.sim.mesh import ClothMesh
from harness.sim.outlines import GARMENT_OUTLINES, Outline
from harness.sim.polygon_mesher import check_mesh, triangulate_polygon

GRID_KEYPOINT_NAMES = (
    "top_left", "top_middle", "top_right",
    "middle_left", "center", "middle_right",
    "bottom_left", "bottom_middle", "bottom_right",
)
GRID_KINDS: tuple[str, ...] = ("square", "rectangle")
GARMENT_KINDS: tuple[str, ...] = tuple(GARMENT_OUTLINES)
CLOTH_KINDS: tuple[str, ...] = GRID_KINDS + GARMENT_KINDS

_MAX_TURN_DEG = 20.0


def grid_mesh(kind: str, width: float, height: float, vertices_per_side: int) -> ClothMesh:
    """A rectangular grid, row-major from the top-left (row 0 at +y), centred at the origin.

    `vertices_per_side` counts vertices along the longer side; it is made odd on both
    sides so that the edge midpoints and the centre are vertices (3x3 keypoint grid).
    """
    long_side = max(width, height)
    n_long = vertices_per_side | 1
    spacing = long_side / (n_long - 1)
    nx = max(3, int(np.rint(width / spacing)) + 1) | 1
    ny = max(3, int(np.rint(height / spacing)) + 1) | 1
    xs = np.linspace(-width / 2, width / 2, nx)
    ys = np.linspace(height / 2, -height / 2, ny)
    gx, gy = np.meshgrid(xs, ys)
    vertices = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    idx = np.arange(nx * ny).reshape(ny, nx)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    # counter-clockwise seen from +z (rows go down in y)
    faces = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)]).astype(np.int64)
    rows = (0, ny // 2, ny - 1)
    cols = (0, nx // 2, nx - 1)
    keypoints = np.array([idx[r, c] for r in rows for c in cols], dtype=np.int64)
    u = (gx.ravel() + width / 2) / width
    v = (gy.ravel() + height / 2) / height
    nocs = np.stack([u, v, np.full(u.shape, 0.5)], axis=1)
    return ClothMesh(kind=kind, vertices=vertices, faces=faces, keypoints=keypoints,
                     keypoint_names=GRID_KEYPOINT_NAMES, nocs=nocs,
                     uvs=np.stack([u, v], axis=1),
                     metadata={"grid_shape": (ny, nx), "spacing": spacing})


def scaled_outline(kind: str, width: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact (unresampled) outline polygon (P, 2) and keypoints (8, 2) in metres."""
    outline = _outline(kind)
    scale = np.array([width, height])
    return outline.points * scale, outline.keypoints * scale


def resample_outline(points: np.ndarray, fixed: np.ndarray, edge_length: float) -> np.ndarray:
    """The closed polygon resampled so its edges are close to `edge_length`.

    Fixed vertices (corners, keypoints) are kept exactly; between two consecutive fixed
    vertices the polyline is cut into round(length / edge_length) equal arc-length pieces
    (at least 1, and on a curve at least one per `_MAX_TURN_DEG` of turning, so that a
    coarse mesh keeps its neckline's shape and area). Without this, the mesher would keep
    every curve sample and every long straight edge as given, leaving boundary edges far
    from the interior's size.
    """
    anchors = np.flatnonzero(fixed)
    if anchors.size == 0:
        raise ValueError("an outline needs at least one fixed vertex")
    n = len(points)
    out: list[np.ndarray] = []
    for k, start in enumerate(anchors):
        stop = anchors[(k + 1) % anchors.size]
        span = (stop - start) % n or n
        chain = points[(start + np.arange(span + 1)) % n]
        seg = np.linalg.norm(np.diff(chain, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        pieces = max(1, _curve_pieces(chain), int(np.rint(cum[-1] / edge_length)))
        s = np.linspace(0.0, cum[-1], pieces + 1)[:-1]
        out.append(np.stack([np.interp(s, cum, chain[:, 0]), np.interp(s, cum, chain[:, 1])], 1))
        out[-1][0] = chain[0]  # exactly the fixed vertex, not an interpolation of it
    return np.concatenate(out, axis=0)


def garment_mesh(kind: str, width: float, height: float, vertices_per_side: int) -> ClothMesh:
    """A triangulated garment of extent (width, height); see the module docstring.

    The first `metadata["num_boundary_vertices"]` vertices are the outline in order: the
    resampled outline, plus midpoints the mesher inserted on some edges of thin regions.
    """
    outline = _outline(kind)
    if vertices_per_side < 3:
        raise ValueError(f"vertices_per_side must be >= 3, got {vertices_per_side}")
    if not (width > 0 and height > 0):
        raise ValueError(f"garment size must be positive, got {width} x {height}")
    scale = np.array([width, height])
    edge = max(width, height) / (vertices_per_side - 1)
    boundary = resample_outline(outline.points * scale, outline.fixed, edge)
    keypoints_xy = outline.keypoints * scale
    on_boundary = np.array([np.any(np.all(np.isclose(boundary, p, atol=1e-12), axis=1))
                            for p in keypoints_xy])
    xy, faces, boundary = triangulate_polygon(boundary, keypoints_xy[~on_boundary], edge)
    nb = len(boundary)
    check_mesh(xy, faces, nb)
    keypoints = np.array([_vertex_at(xy, p) for p in keypoints_xy], dtype=np.int64)
    vertices = np.column_stack([xy, np.zeros(len(xy))])
    uv = xy / scale + 0.5
    nocs = np.column_stack([uv, np.full(len(xy), 0.5)])
    return ClothMesh(kind=kind, vertices=vertices, faces=faces, keypoints=keypoints,
                     keypoint_names=outline.keypoint_names, nocs=nocs, uvs=uv.copy(),
                     metadata={"edge_length": edge, "num_boundary_vertices": nb})


def make_cloth_mesh(kind: str, width: float, height: float, vertices_per_side: int) -> ClothMesh:
    """The canonical mesh of a cloth kind (flat, centred, z = 0), one of `CLOTH_KINDS`."""
    if kind in GRID_KINDS:
        return grid_mesh(kind, width, height, vertices_per_side)
    if kind in GARMENT_KINDS:
        return garment_mesh(kind, width, height, vertices_per_side)
    raise ValueError(f"unknown cloth kind {kind!r}; valid kinds: {', '.join(CLOTH_KINDS)}")


def _outline(kind: str) -> Outline:
    try:
        factory = GARMENT_OUTLINES[kind]
    except KeyError:
        raise ValueError(
            f"unknown garment kind {kind!r}; valid kinds: {', '.join(GARMENT_KINDS)}"
        ) from None
    return factory()


def _curve_pieces(chain: np.ndarray) -> int:
    """Pieces needed so no resampled edge turns more than `_MAX_TURN_DEG` along the curve."""
    d = np.diff(chain, axis=0)
    if len(d) < 2:
        return 1
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(heading) + np.pi) % (2 * np.pi) - np.pi).sum()
    return int(np.ceil(turn / np.deg2rad(_MAX_TURN_DEG) - 1e-9))


def _vertex_at(xy: np.ndarray, point: np.ndarray) -> int:
    """Index of the mesh vertex at `point` (keypoints are fixed mesher inputs, so exact)."""
    d = np.linalg.norm(xy - point, axis=1)
    i = int(np.argmin(d))
    if d[i] > 1e-9:
        raise RuntimeError(f"keypoint {point} is not a mesh vertex (nearest {d[i]:.3g} m)")
    return i
