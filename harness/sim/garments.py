"""Procedural cloth meshes with named keypoints and NOCS coordinates.

(Placeholder with the grid only; garments follow.)
"""

from __future__ import annotations

import numpy as np

from harness.sim.mesh import ClothMesh

GRID_KEYPOINT_NAMES = (
    "top_left", "top_middle", "top_right",
    "middle_left", "centre", "middle_right",
    "bottom_left", "bottom_middle", "bottom_right",
)


def grid_mesh(kind: str, width: float, height: float, vertices_per_side: int) -> ClothMesh:
    """A rectangular grid, row-major from the top-left (row 0 at +y), centred at the origin.

    `vertices_per_side` counts vertices along the longer side; it is made odd on both
    sides so that the edge midpoints and the centre are vertices (3x3 keypoint grid).
    """
    long_side = max(width, height)
    n_long = vertices_per_side | 1
    spacing = long_side / (n_long - 1)
    nx = max(3, int(round(width / spacing)) + 1) | 1
    ny = max(3, int(round(height / spacing)) + 1) | 1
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


def make_cloth_mesh(kind: str, width: float, height: float, vertices_per_side: int) -> ClothMesh:
    """The canonical mesh of a cloth kind (flat, centred, z = 0)."""
    if kind in ("square", "rectangle"):
        return grid_mesh(kind, width, height, vertices_per_side)
    raise ValueError(f"unknown cloth kind {kind!r}; valid kinds: rectangle, square")
