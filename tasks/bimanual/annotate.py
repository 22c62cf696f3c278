"""From the two pickers' grasps to a language instruction (the paper's Sec. III-B pipeline).

Order of decisions, as in the appendix "Language annotations" and the official code
(Barbany/bifold, `bifold/data/vr_folding_utils.py`, `add_actions_to_dataset`):

1. the pick's common location by Algorithm 1 (`tasks.bimanual.heuristics`);
2. a sleeve flag -> a sleeve template with {which} = the pick (the place is not labelled);
3. otherwise the place's common location by Algorithm 1 given the pick; the same location
   for both -> a refinement template ({which} = that location), else a generic fold
   ({which1} = pick, {which2} = place); {garment} is the garment's word;
4. a one-arm action gets " only using the {left/right} arm" before its final full stop.

Template draws use the caller's `random.Random` through `tasks.language.choose`, so the same
seed gives the same instruction.
"""

from __future__ import annotations

import random
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from tasks.bimanual.heuristics import Common, common_location
from tasks.bimanual.locations import HORIZONTAL, PickerLocation, check_kind, check_word
from tasks.bimanual.semantic import picker_location, place_vertices
from tasks.bimanual.templates import ONE_ARM_SUFFIX, templates
from tasks.language import choose, fill

#: The {garment} word per cloth kind. The official code uses VR-Folding's category names
#: lower-cased ("tshirt", "trousers", "skirt", "top"); the paper's real-world towel reads
#: "towel" (our rectangle); a square cloth is Deng's "cloth".
GARMENT_WORDS: dict[str, str] = {
    "tshirt": "tshirt", "trousers": "trousers", "skirt": "skirt", "top": "top",
    "rectangle": "towel", "square": "cloth",
}


@dataclass(frozen=True)
class Annotation:
    """One annotated bimanual (or one-arm) pick-and-place action."""

    kind: str  # "sleeves", "refine" or "fold": which table the template came from
    pick: Common
    place: Common | None  # None for a sleeve action (its place is not labelled)
    arm: str | None  # "left"/"right" for a one-arm action, None when both arms act
    template: str
    instruction: str


def garment_word(kind: str) -> str:
    return GARMENT_WORDS[check_kind(kind)]


def with_one_arm(instruction: str, arm: str) -> str:
    """Append the one-arm suffix before the final full stop (as the official code does)."""
    check_word(arm, HORIZONTAL, "arm")
    if not instruction.endswith("."):
        raise ValueError(f"instruction {instruction!r} does not end with a full stop")
    return instruction[:-1] + ONE_ARM_SUFFIX.format(arm=arm) + "."


def annotate(garment: str, left_pick: PickerLocation | None, right_pick: PickerLocation | None,
             left_place: PickerLocation | None, right_place: PickerLocation | None,
             rng: random.Random, pool: str = "paper") -> Annotation:
    """The instruction of an action from each picker's pick and place locations.

    An idle arm has None for both its pick and its place. `pool` is "paper" (every template
    of the paper's tables, as the paper draws), "seen" or "unseen" (`tasks.bimanual.templates`).
    """
    word = garment_word(garment)
    if (left_pick is None) != (left_place is None) or (right_pick is None) != (right_place is None):
        raise ValueError("each arm needs both a pick and a place location, or neither")
    arm = _one_arm(left_pick, right_pick)
    pick = common_location(*_words(left_pick), *_words(right_pick), "pick", garment)
    place: Common | None = None
    if pick.sleeve:
        kind, words = "sleeves", {"which": pick.location}
    else:
        place = common_location(*_words(left_place), *_words(right_place), "place", garment,
                                s_pick=pick.location)
        if place.location == pick.location:
            kind, words = "refine", {"which": pick.location, "garment": word}
        else:
            kind, words = "fold", {"which1": pick.location, "which2": place.location,
                                   "garment": word}
    template = choose(rng, templates(kind, pool))
    text = fill(template, words)
    if arm is not None:
        text = with_one_arm(text, arm)
    return Annotation(kind, pick, place, arm, template, text)


def annotate_grasps(garment: str, canonical: Sequence[Sequence[float]],
                    start_positions: Sequence[Sequence[float]],
                    left: tuple[Iterable[int], Iterable[Sequence[float]]] | None,
                    right: tuple[Iterable[int], Iterable[Sequence[float]]] | None,
                    rng: random.Random, pool: str = "paper") -> Annotation:
    """`annotate` from raw grasps: per arm, the grasped vertex ids and their final positions.

    `canonical` are the garment's per-vertex canonical coordinates
    (`tasks.bimanual.canonical`), `start_positions` the cloth's vertex positions when the
    action starts; the place location is that of the start mesh's vertices nearest to the
    final positions (`tasks.bimanual.semantic.place_vertices`). None for an idle arm.
    """
    locs: list[PickerLocation | None] = []
    for grasp in (left, right):
        if grasp is None:
            locs += [None, None]
            continue
        ids, points = grasp
        placed = place_vertices(start_positions, points)
        locs += [picker_location(canonical, ids, garment),
                 picker_location(canonical, placed, garment)]
    return annotate(garment, locs[0], locs[2], locs[1], locs[3], rng, pool)


def _words(loc: PickerLocation | None) -> tuple[str | None, str | None]:
    return (None, None) if loc is None else (loc.vertical, loc.horizontal)


def _one_arm(left: PickerLocation | None, right: PickerLocation | None) -> str | None:
    if left is None and right is None:
        raise ValueError("an action needs at least one arm; both are idle")
    if right is None:
        return "left"
    if left is None:
        return "right"
    return None
