"""Quality triangulation of a simple polygon at a target edge length, on scipy's Delaunay.

Why this module exists: no permissively licensed Python package we know of ships, as a
wheel, constrained quality meshing of a polygon (Triangle's C code restricts commercial
redistribution, see the README), and scipy's `Delaunay` only triangulates the points it
is given. So the point placement and smoothing are written here:

1. the boundary samples (already at the target spacing) and the fixed interior points
   (keypoints) are kept exactly and never move;
2. interior points start on a hexagonal lattice at the target spacing, kept only if
   inside the polygon, at least `_MIN_WALL` spacings from the boundary and from a fixed
   interior point;
3. a fixed number of DistMesh-style smoothing steps (Persson and Strang, 2004) move the
   interior points only: every Delaunay edge shorter than a common rest length pushes
   its ends apart (repulsive springs, which fill the domain evenly), and a step that
   would bring a point closer to the boundary than `_MIN_WALL` spacings is not taken;
4. Delaunay triangles are kept where their centroid is inside the polygon. Interior
   points that encroach on a boundary edge (lie inside its diametral circle) are dropped
   before each triangulation, and four far frame points keep the outline off the convex
   hull, so every boundary edge is a Delaunay edge (the mesh conforms to the outline)
   and the centroid test is exact;
5. where a region is too thin for the lattice (coarse sleeves, straps), a few rounds of
   Ruppert-style refinement fix triangles below `MIN_ANGLE_DEG`: a bad triangle's
   circumcentre is added, or, if it would encroach on a boundary edge, that edge is split
   at its midpoint (so outline vertices are never moved or removed, but an outline edge
   may become two collinear mesh edges, as Triangle also did).

No random numbers and a fixed iteration count: the same input gives identical arrays.
`check_mesh` verifies what the callers rely on (conforming, one connected manifold piece
without holes, no unused vertex).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

MIN_ANGLE_DEG = 30.0
SMOOTHING_STEPS = 40
REFINE_ROUNDS = 8
# Interior lattice spacing relative to the boundary's: Triangle (the mesher before this
# one) left edges about 0.9 of the target; 0.86 keeps the vertex counts within ~12 % of
# its (benchmarks/mesh_quality.py), so physics costs and calibrations carry over.
_INTERIOR_SPACING = 0.86
_MIN_WALL = 0.6  # least distance of a free interior point to the boundary, in spacings
_F_SCALE = 1.2  # rest length over the mean edge length: springs only push (DistMesh)
_STEP = 0.2  # fraction of the net spring force applied per smoothing step


def triangulate_polygon(boundary: np.ndarray, fixed_interior: np.ndarray, spacing: float,
                        steps: int = SMOOTHING_STEPS
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xy (N, 2), faces (F, 3), boundary (B', 2)) of the counter-clockwise polygon
    `boundary` (B, 2).

    The returned boundary is the input one with, where a thin region needed it, midpoints
    of some edges inserted (every input vertex is kept, in order). The first B' vertices
    of xy are that boundary, then `fixed_interior` (K, 2), then the other interior points.
    Faces are counter-clockwise.
    """
    interior = np.reshape(fixed_interior, (-1, 2))
    free = _lattice_points(boundary, interior, _INTERIOR_SPACING * spacing)
    for _ in range(steps):
        free = _smoothing_step(boundary, np.vstack([boundary, interior]), free, spacing)
    free = _drop_encroaching(boundary, free)
    for _ in range(REFINE_ROUNDS):
        refined = _refine(boundary, interior, free)
        if refined is None:
            break
        boundary, free = refined
    xy = np.vstack([boundary, interior, free])
    return xy, _inside_faces(boundary, xy), boundary


def _refine(boundary: np.ndarray, interior: np.ndarray, free: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray] | None:
    """One round of Ruppert-style refinement, or None if no triangle is below the
    minimum angle: each bad triangle's circumcentre is added, unless it encroaches on a
    boundary edge (or lies outside), in which case that edge is split at its midpoint."""
    xy = np.vstack([boundary, interior, free])
    faces = _inside_faces(boundary, xy)
    if not np.any(min_angles(xy, faces) < MIN_ANGLE_DEG):
        return None
    angles = min_angles(xy, faces)
    worst = np.flatnonzero(angles < MIN_ANGLE_DEG)
    bad = faces[worst[np.argsort(angles[worst], kind="stable")]]
    centres = _spread(_circumcentres(xy, bad), _circumradii(xy, bad))
    hit = _encroached_edge(boundary, centres)
    inside = inside_polygon(centres, boundary)
    split = np.unique(hit[hit >= 0])
    split = np.union1d(split, _nearest_edge(boundary, centres[(hit < 0) & ~inside]))
    add = centres[(hit < 0) & inside]
    if len(split):
        mid = 0.5 * (boundary[split] + np.roll(boundary, -1, axis=0)[split])
        boundary = np.insert(boundary, split + 1, mid, axis=0)
    free = _drop_encroaching(boundary, np.vstack([free, add]))
    return boundary, free


def min_angles(xy: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) smallest interior angle of each triangle, degrees."""
    angles = []
    for i in range(3):
        a, b, c = xy[faces[:, i]], xy[faces[:, (i + 1) % 3]], xy[faces[:, (i + 2) % 3]]
        u, v = b - a, c - a
        cos = (u * v).sum(1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.min(angles, axis=0)


def _circumcentres(xy: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a, b, c = xy[faces[:, 0]], xy[faces[:, 1]], xy[faces[:, 2]]
    u, v = b - a, c - a
    d = 2.0 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    uu, vv = (u * u).sum(1), (v * v).sum(1)
    x = (v[:, 1] * uu - u[:, 1] * vv) / d
    y = (u[:, 0] * vv - v[:, 0] * uu) / d
    return a + np.stack([x, y], axis=1)


def _circumradii(xy: np.ndarray, faces: np.ndarray) -> np.ndarray:
    return np.linalg.norm(_circumcentres(xy, faces) - xy[faces[:, 0]], axis=1)


def _spread(centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Centres in order, skipping any within half its circumradius of one already taken
    (neighbouring bad triangles often share nearly the same circumcentre)."""
    taken: list[np.ndarray] = []
    for c, r in zip(centres, radii, strict=True):
        if all(np.linalg.norm(c - t) > 0.5 * r for t in taken):
            taken.append(c)
    return np.reshape(taken, (-1, 2))


def _encroached_edge(boundary: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(P,) index of the first boundary edge whose diametral circle holds the point, or -1."""
    mid = 0.5 * (boundary + np.roll(boundary, -1, axis=0))
    radius = 0.5 * np.linalg.norm(np.roll(boundary, -1, axis=0) - boundary, axis=1)
    inside = np.linalg.norm(points[:, None] - mid[None], axis=-1) <= radius[None] * (1 + 1e-9)
    return np.where(inside.any(axis=1), inside.argmax(axis=1), -1)


def _nearest_edge(boundary: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(P,) index of the boundary edge nearest each point."""
    d = np.roll(boundary, -1, axis=0) - boundary
    rel = points[:, None, :] - boundary[None, :, :]
    t = np.clip((rel * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * d, axis=-1).argmin(axis=1)


def check_mesh(xy: np.ndarray, faces: np.ndarray, num_boundary: int) -> None:
    """Raise RuntimeError unless the mesh conforms to the boundary polygon (vertices
    0..B-1 in order), is one connected manifold piece without holes (a disc: V - E + F
    = 1), and uses every vertex."""
    if len(np.unique(faces)) != len(xy):
        raise RuntimeError("mesh has unused vertices")
    edges, counts = _edge_counts(faces)
    if np.any(counts > 2):
        raise RuntimeError("mesh is not manifold (an edge has more than two triangles)")
    b = np.arange(num_boundary)
    outline = np.sort(np.stack([b, (b + 1) % num_boundary], axis=1), axis=1)
    border = {tuple(e) for e in edges[counts == 1]}
    if border != {tuple(e) for e in outline}:
        raise RuntimeError("mesh boundary is not the outline (non-conforming, or a hole)")
    if _components(faces) != 1 or len(xy) - len(edges) + len(faces) != 1:
        raise RuntimeError("mesh is not one connected piece without holes")


def signed_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance of each point to the polygon's boundary, negative inside."""
    a = polygon
    d = np.roll(polygon, -1, axis=0) - a
    rel = points[:, None, :] - a[None, :, :]
    t = np.clip((rel * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
    dist = np.linalg.norm(rel - t[..., None] * d, axis=-1).min(axis=1)
    return np.where(inside_polygon(points, polygon), -dist, dist)


def inside_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd (crossing number) point-in-polygon test."""
    x, y = points[:, 0:1], points[:, 1:2]
    x0, y0 = polygon[:, 0], polygon[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    straddles = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return (np.count_nonzero(straddles & (x < x_cross), axis=1) % 2) == 1


def _lattice_points(boundary: np.ndarray, fixed_interior: np.ndarray,
                    spacing: float) -> np.ndarray:
    """Hexagonal lattice points (rows along x, through the origin) well inside the polygon."""
    lo, hi = boundary.min(axis=0), boundary.max(axis=0)
    row = spacing * np.sqrt(3.0) / 2.0
    js = np.arange(np.floor(lo[1] / row), np.ceil(hi[1] / row) + 1)
    is_ = np.arange(np.floor(lo[0] / spacing) - 1, np.ceil(hi[0] / spacing) + 1)
    gi, gj = np.meshgrid(is_, js)
    pts = np.stack([(gi + 0.5 * (gj % 2)).ravel() * spacing, gj.ravel() * row], axis=1)
    keep = signed_distance(pts, boundary) <= -_MIN_WALL * spacing
    if len(fixed_interior):
        near = np.linalg.norm(pts[:, None] - fixed_interior[None], axis=-1).min(axis=1)
        keep &= near >= _MIN_WALL * spacing
    return pts[keep]


def _smoothing_step(boundary: np.ndarray, fixed: np.ndarray, free: np.ndarray,
                    spacing: float) -> np.ndarray:
    """One DistMesh step on the free points; moves that leave the safe region are undone."""
    nf = len(fixed)
    free = _drop_encroaching(boundary, free)
    xy = np.vstack([fixed, free])
    faces = _inside_faces(boundary, xy)
    edges = _edge_counts(faces)[0]
    vec = xy[edges[:, 0]] - xy[edges[:, 1]]
    length = np.linalg.norm(vec, axis=1)
    rest = _F_SCALE * np.sqrt(np.mean(length**2))
    push = (np.maximum(rest - length, 0.0) / length)[:, None] * vec
    force = np.zeros_like(xy)
    np.add.at(force, edges[:, 0], push)
    np.add.at(force, edges[:, 1], -push)
    moved = free + _STEP * force[nf:]
    ok = signed_distance(moved, boundary) <= -_MIN_WALL * spacing
    return np.where(ok[:, None], moved, free)


def _drop_encroaching(boundary: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Free points outside every boundary edge's diametral circle (so the edges are
    Delaunay edges whatever the free points do)."""
    mid = 0.5 * (boundary + np.roll(boundary, -1, axis=0))
    radius = 0.5 * np.linalg.norm(np.roll(boundary, -1, axis=0) - boundary, axis=1)
    d = np.linalg.norm(free[:, None] - mid[None], axis=-1)
    return free[np.all(d > radius[None] * (1.0 + 1e-9), axis=1)]


def _inside_faces(boundary: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Delaunay triangles of `xy` whose centroid is inside the polygon, counter-clockwise."""
    # Four far-away frame points keep the polygon off the convex hull: Qhull leaves flat
    # triangles on collinear hull points, which would break the outline's straight edges.
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    c, r = 0.5 * (lo + hi), 4.0 * float(np.max(hi - lo))
    frame = c + r * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    faces = Delaunay(np.vstack([xy, frame])).simplices.astype(np.int64)
    faces = faces[np.all(faces < len(xy), axis=1)]
    keep = inside_polygon(xy[faces].mean(axis=1), boundary)
    return _counter_clockwise(xy, faces[keep])


def _counter_clockwise(xy: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a, b, c = xy[faces[:, 0]], xy[faces[:, 1]], xy[faces[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    out = faces.copy()
    flip = cross < 0
    out[flip] = out[flip][:, [0, 2, 1]]
    return out


def _edge_counts(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique sorted edges and how many triangles share each."""
    pairs = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]),
                    axis=1)
    edges, counts = np.unique(pairs, axis=0, return_counts=True)
    return edges, counts


def _components(faces: np.ndarray) -> int:
    """Number of connected pieces of the triangle set (union-find on vertices)."""
    parent = np.arange(int(faces.max()) + 1)

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = int(parent[i])
        return i

    for a, b, c in faces:
        for u, v in ((a, b), (b, c)):
            ru, rv = root(int(u)), root(int(v))
            if ru != rv:
                parent[ru] = rv
    return len({root(int(i)) for i in np.unique(faces)})
