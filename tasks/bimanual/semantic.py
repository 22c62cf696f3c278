"""Semantic grasp locations: thresholding the canonical coordinates of grasped vertices.

The paper (Sec. III-B "Semantic grasp locations"; appendix "Language annotations" and its
figure of each category coloured by thresholding) splits the canonical space by axis-aligned
thresholds along left-right and top-bottom, not front-rear. Neither the paper nor its figure
gives numbers; the official code (Barbany/bifold, `bifold/data/vr_folding_utils.py`,
`nocs_to_text`) uses 0.5 on both axes, for every category (`get_text_location` never
overrides the defaults). We do the same: `THRESHOLDS` holds them per category so that a
category can be tuned without touching the logic, but every entry is the official 0.5.

A picker grasps several vertices; its location is the majority vote over them, as in
`nocs_to_text`: the "high" word (right, top) when strictly more than half of the vertices
lie at or above the threshold, the "low" word (left, bottom) otherwise. So an exact tie
(an even count split half and half) goes to the low side, as the official rule sends ties to
its low side. (VR-Folding's NOCS x grows towards the garment's left, so there a tie reads
"right"; ours reads "left". Ties need exactly half the grasp on each side of a centre line.)

Place locations: the paper infers them from the vertices of the mesh *at the start of the
action* nearest to the picker's final position (Sec. III-B; `nocs_to_text` with
`action_type="place"`): `place_vertices` finds them, and `picker_location` labels them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from tasks.bimanual.locations import CLOTH_KINDS, PickerLocation, check_kind


@dataclass(frozen=True)
class Thresholds:
    """Axis-aligned cuts of the canonical space: u (left-right) and v (bottom-top)."""

    horizontal: float = 0.5
    vertical: float = 0.5


#: Per category; all the official 0.5 (see the module docstring).
THRESHOLDS: dict[str, Thresholds] = {kind: Thresholds() for kind in CLOTH_KINDS}


def thresholds_for(kind: str) -> Thresholds:
    return THRESHOLDS[check_kind(kind)]


def grasp_ids(canonical: Sequence[Sequence[float]], vertex_ids: Iterable[int]) -> list[int]:
    """A grasp's vertex ids as ints; a one-line ValueError for none or one out of range."""
    ids = [int(i) for i in vertex_ids]
    if not ids:
        raise ValueError("a grasp needs at least one vertex id")
    n = len(canonical)
    bad = [i for i in ids if not 0 <= i < n]
    if bad:
        raise ValueError(f"vertex ids {bad} out of range for {n} vertices")
    return ids


def picker_location(canonical: Sequence[Sequence[float]], vertex_ids: Iterable[int],
                    kind: str) -> PickerLocation:
    """The semantic location of a grasp (one vertex or several), by majority vote."""
    ids = grasp_ids(canonical, vertex_ids)
    cut = thresholds_for(kind)
    right = sum(canonical[i][0] >= cut.horizontal for i in ids)
    top = sum(canonical[i][1] >= cut.vertical for i in ids)
    half = len(ids) // 2
    return PickerLocation(vertical="top" if top > half else "bottom",
                          horizontal="right" if right > half else "left")


def vertex_location(canonical: Sequence[Sequence[float]], vertex_id: int,
                    kind: str) -> PickerLocation:
    """The semantic location of one vertex."""
    return picker_location(canonical, [vertex_id], kind)


def place_vertices(start_positions: Sequence[Sequence[float]],
                   place_points: Iterable[Sequence[float]]) -> tuple[int, ...]:
    """For each place point, the id of the nearest vertex of the mesh at the action's start.

    Positions are (N, 3) world coordinates of the cloth when the pick happens; the place
    points are where the grasped vertices end up. Ties go to the lowest vertex id.
    """
    verts = [(float(p[0]), float(p[1]), float(p[2])) for p in start_positions]
    if not verts:
        raise ValueError("the start mesh has no vertices")
    out = []
    for q in place_points:
        qx, qy, qz = float(q[0]), float(q[1]), float(q[2])
        d = [(x - qx) ** 2 + (y - qy) ** 2 + (z - qz) ** 2 for x, y, z in verts]
        out.append(min(range(len(d)), key=d.__getitem__))
    if not out:
        raise ValueError("no place points given")
    return tuple(out)
