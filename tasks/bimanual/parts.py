"""Named garment parts (sleeves, legs, waistband, straps, hem) by thresholding canonical axes.

The paper's appendix ("Language annotations") says axis-aligned thresholds on NOCS
"distinguish key parts such as sleeves, legs, and waistbands"; the templates only ever name
the sleeve, through Algorithm 1's sleeve flag, which fires for a T-shirt's whole top half
(`tasks.bimanual.heuristics`). These finer parts are for pictures, checks and later tasks.
The paper gives no numbers, so each cut below is read off our templates'
geometry (`harness/sim/outlines.py`, outline coordinates in [-0.5, 0.5], canonical = + 0.5)
or, where a part has no edge in the outline (a waistband or hem band), chosen:

- T-shirt sleeves: outside the body's side seams, |x| > 0.27 -> u < 0.23 or u > 0.77
  (the cuffs, sleeve tips and the sleeve's underarm edge are all out there).
- Trousers legs: below the crotch, y < 0.15 -> v < 0.65, split at u = 0.5.
- Waistband (trousers, skirt): the top tenth, v >= 0.9 (chosen: the outline has no band).
- Skirt hem: the bottom tenth, v < 0.1 (chosen, as the waistband).
- Top straps: above the neckline's lowest point, y > 0.25 -> v > 0.75, split at u = 0.5.

A vertex in none of its garment's parts is "body". Square and rectangle cloths have none.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence

from tasks.bimanual.locations import check_kind
from tasks.bimanual.semantic import grasp_ids

Rule = tuple[str, Callable[[float, float], bool]]

_SLEEVE_SEAM = 0.5 - 0.27
_CROTCH = 0.5 + 0.15
_BAND = 0.1
_NECK_BOTTOM = 0.5 + 0.25
# Vertices exactly on a cut (the side seam's armpit and shoulder, the crotch) belong to the
# body: the cuts are strict by this margin, so rounding of u, v cannot move them.
_EPS = 1e-9

#: Per kind, rules tried in order: (part name, predicate on (u, v)); first match wins.
PART_RULES: dict[str, tuple[Rule, ...]] = {
    "square": (),
    "rectangle": (),
    "tshirt": (
        ("left sleeve", lambda u, v: u < _SLEEVE_SEAM - _EPS),
        ("right sleeve", lambda u, v: u > 1 - _SLEEVE_SEAM + _EPS),
    ),
    "trousers": (
        ("waistband", lambda u, v: v >= 1 - _BAND),
        ("left leg", lambda u, v: v < _CROTCH - _EPS and u < 0.5),
        ("right leg", lambda u, v: v < _CROTCH - _EPS and u >= 0.5),
    ),
    "skirt": (
        ("waistband", lambda u, v: v >= 1 - _BAND),
        ("hem", lambda u, v: v < _BAND),
    ),
    "top": (
        ("left strap", lambda u, v: v > _NECK_BOTTOM + _EPS and u < 0.5),
        ("right strap", lambda u, v: v > _NECK_BOTTOM + _EPS and u >= 0.5),
    ),
}
BODY = "body"


def part_names(kind: str) -> tuple[str, ...]:
    """The parts of a kind, in rule order, then "body"."""
    return (*(name for name, _ in _rules(kind)), BODY)


def vertex_parts(canonical: Sequence[Sequence[float]], kind: str) -> tuple[str, ...]:
    """The part of every vertex."""
    rules = _rules(kind)
    return tuple(_part(rules, float(c[0]), float(c[1])) for c in canonical)


def grasp_part(canonical: Sequence[Sequence[float]], vertex_ids: Iterable[int],
               kind: str) -> str:
    """The part most of the grasped vertices are in (ties: the earlier part in rule order)."""
    ids = grasp_ids(canonical, vertex_ids)
    rules = _rules(kind)
    counts = Counter(_part(rules, float(canonical[i][0]), float(canonical[i][1])) for i in ids)
    order = part_names(kind)
    return max(order, key=lambda name: (counts[name], -order.index(name)))


def _rules(kind: str) -> tuple[Rule, ...]:
    return PART_RULES[check_kind(kind)]


def _part(rules: tuple[Rule, ...], u: float, v: float) -> str:
    for name, test in rules:
        if test(u, v):
            return name
    return BODY
