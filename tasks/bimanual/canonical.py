"""Canonical (NOCS-style) coordinates of garment vertices, from the flat rest mesh.

The paper labels grasps by the NOCS coordinates of the grasped vertices (Sec. III-B,
"Semantic grasp locations"; appendix "Language annotations"). VR-Folding ships a NOCS
mesh per garment, normalised per category. Our garments are made flat from one 2-D template
per category (`harness/sim/outlines.py`, every outline's bounding box is exactly
[-0.5, 0.5]^2) scaled to (width, height) (`harness/sim/garments.py`), so the template
itself is the category's canonical space: normalising the rest mesh's bounding box to
[0, 1]^2 maps every size of a category onto the same coordinates, and a vertex's
coordinates say where it is on the template whatever the garment's size.

The coordinates belong to vertices, not to positions: compute them once from the rest mesh
and index them by vertex id afterwards, and they stay valid however the cloth deforms (the
paper tracks NOCS across frames the same way, appendix Fig. "NOCS tracking"). Axes: u to the
right (image-right of the canonical pose), v up (towards the neckline or waistband), w = 0.5
(front/rear: our garments are a single flat layer, and the paper does not threshold it).
These equal `ClothMesh.nocs` of `harness.sim.garments.make_cloth_mesh` (pinned by
tests/tasks/test_bimanual_annotation.py); this module exists so that `tasks` can compute them
without importing the simulator side.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

Canonical = tuple[tuple[float, float, float], ...]

FLAT_DEPTH = 0.5  # the front/rear coordinate of a single flat layer


def canonical_coordinates(rest_vertices: Iterable[Sequence[float]], width: float,
                          height: float) -> Canonical:
    """(N, 3) canonical coordinates in [0, 1] of a garment's flat rest mesh, one per vertex.

    `rest_vertices` are the canonical-pose positions (N, 2 or 3) of a garment of extent
    (width, height), as `make_cloth_mesh(kind, width, height, ...)` returns them: flat,
    centred at the origin, "up" along +y. Dividing by the template's extent rather than by
    the vertices' bounding box keeps the coordinates those of the template even where the
    mesh does not reach the template's box exactly (the skirt's curved hem is resampled, so
    its lowest vertex may sit above y = -height/2). A rotated (placed) or deformed mesh is
    not a rest mesh; its coordinates are those of its rest mesh, looked up by vertex id.
    """
    if not (width > 0 and height > 0):
        raise ValueError(f"garment extent must be positive, got {width} x {height}")
    out = []
    for p in rest_vertices:
        u, v = float(p[0]) / width + 0.5, float(p[1]) / height + 0.5
        if not (-_TOL <= u <= 1 + _TOL and -_TOL <= v <= 1 + _TOL):
            raise ValueError(
                f"vertex ({p[0]}, {p[1]}) is outside the {width} x {height} extent: "
                "pass the flat rest mesh, centred at the origin"
            )
        out.append((_unit(u), _unit(v), FLAT_DEPTH))
    if not out:
        raise ValueError("a rest mesh needs at least one vertex")
    return tuple(out)


_TOL = 1e-9


def _unit(value: float) -> float:
    """Clamp rounding noise so the coordinates are exactly within [0, 1]."""
    return min(1.0, max(0.0, value))
