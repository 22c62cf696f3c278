"""The instruction templates of the BiFold paper's appendix, and their seen/unseen split.

Three tables (appendix "Language annotations"): sleeve manipulations, small refinements and
generic folds; the official code holds the same lists (Barbany/bifold,
`bifold/data/vr_folding_utils.py`, `folding_actions`) and draws from each whole list
(`random.choice`): the paper's bimanual data has no seen/unseen language split, and its
bimanual evaluation (Table II) tests held-out demonstrations, not paraphrases.

Two of the tables are, however, Deng et al.'s unimanual lists run together, seen list first
(the official code says the prompts come from Deng's demonstrator): the sleeve table is
TshirtFold's sleeve family (16 seen + 4 unseen), and the fold table is TrousersFold's
leg-over-leg family (16 seen + 4 unseen) with "Trousers" made the {garment} field. We keep
that split, so that an unseen-instruction split means here what it means in the unimanual
tasks (paraphrases no training instruction used): `template_set(kind)` is a
`tasks.protocol_data.TemplateSet` cleaned the same way (exact duplicates dropped: the
sleeve table repeats "...to the centerline of the shirt." as Deng's list does). The
refinement table is the paper's own and has no unseen part (`unseen` is empty).
tests/tasks/test_bimanual_annotation.py checks the split against Deng's lists.

Provenance: the text is transcribed from the paper's three tables; the official code
(Barbany/bifold) holds the same strings, under the MIT
licence whose notice (Copyright (c) 2025 Oriol Barbany) the repository's LICENSE carries
(tasks/data/README.md explains the same route for Deng's protocol data).
"""

from __future__ import annotations

import functools

from tasks.protocol_data import TemplateSet

KINDS: tuple[str, ...] = ("sleeves", "refine", "fold")
POOLS: tuple[str, ...] = ("paper", "seen", "unseen")

#: The paper's tables verbatim, in the paper's order (duplicates included).
PAPER_TABLES: dict[str, tuple[str, ...]] = {
    "sleeves": (
        "Fold the {which} sleeve towards the inside.",
        "Inwardly fold the {which} sleeve.",
        "Fold the {which} sleeve towards the body.",
        "Bend the {which} sleeve towards the inside.",
        "Fold the {which} sleeve to the center.",
        "Fold the {which} sleeve towards the middle.",
        "Bring the {which} sleeve to the center.",
        "Fold the {which} sleeve inward to the halfway point.",
        "Tuck the {which} sleeve towards the center.",
        "Meet the {which} sleeve at the center.",
        "Fold the {which} sleeve to the midpoint.",
        "Center the {which} sleeve.",
        "Align the {which} sleeve to the center.",
        "Fold the {which} sleeve to the axis.",
        "Bring the {which} sleeve to the median.",
        "Fold the {which} sleeve to the central point.",
        "Fold the {which} sleeve towards the midpoint of the shirt.",
        "Bring the {which} sleeve to the center seam.",
        "Fold the {which} sleeve to the centerline of the shirt.",
        "Fold the {which} sleeve to the centerline of the shirt.",
    ),
    "refine": (
        "Fold the {which} part of the {garment} neatly.",
        "Align the {which} part of the {garment} properly.",
        "Arrange the {which} part of the {garment} neatly.",
        "Straighten out the {which} part of the {garment}.",
        "Place the {which} part of the {garment} in the correct position.",
        "Ensure the {which} part of the {garment} is well-positioned.",
    ),
    "fold": (
        "Fold the {garment} in half, {which1} to {which2}.",
        "Fold the {garment} from the {which1} side towards the {which2} side.",
        "Fold the {garment} in half, starting from the {which1} and ending at the {which2}.",
        "Fold the {garment}, {which1} side over {which2} side.",
        "Bend the {garment} in half, from {which1} to {which2}.",
        "Fold the {garment}, making sure the {which1} side touches the {which2} side.",
        "Fold the {garment}, bringing the {which1} side to meet the {which2} side.",
        "Crease the {garment} down the middle, from {which1} to {which2}.",
        "Fold the {garment} in half horizontally, {which1} to {which2}.",
        "Make a fold in the {garment}, starting from the {which1} and ending at the {which2}.",
        "Fold the {garment} in half, aligning the {which1} and {which2} sides.",
        "Fold the {garment}, ensuring the {which1} side meets the {which2} side.",
        "Fold the {garment}, orientating from the {which1} towards the {which2}.",
        "Fold the {garment} cleanly, from the {which1} side to the {which2} side.",
        "Fold the {garment} in half, with the {which1} side overlapping the {which2}.",
        "Create a fold in the {garment}, going from {which1} to {which2}.",
        "Bring the {which1} side of the {garment} towards the {which2} side and fold them "
        "in half.",
        "Fold the waistband of the {garment} in half, from {which1} to {which2}.",
        "Fold the {garment} neatly, from the {which1} side to the {which2} side.",
        "Fold the {garment}, making a crease from the {which1} to the {which2}.",
    ),
}

#: How many leading entries of each table are Deng's seen list (the rest are his unseen).
SEEN_COUNT: dict[str, int] = {"sleeves": 16, "refine": 6, "fold": 16}

#: The one-arm suffix (Sec. III-B): appended before the final full stop.
ONE_ARM_SUFFIX = " only using the {arm} arm"


@functools.cache
def template_set(kind: str) -> TemplateSet:
    """The cleaned seen/unseen split of one table (see the module docstring)."""
    table = _table(kind)
    seen, seen_dups = _dedupe(table[: SEEN_COUNT[kind]])
    unseen_all, unseen_dups = _dedupe(table[SEEN_COUNT[kind] :])
    unseen = tuple(t for t in unseen_all if t not in seen)
    leaks = tuple(t for t in unseen_all if t in seen)
    return TemplateSet(family=kind, seen=seen, unseen=unseen, leaks_removed=leaks,
                       duplicates_removed=seen_dups + unseen_dups)


def templates(kind: str, pool: str) -> tuple[str, ...]:
    """The templates of `kind` to draw from: the paper's whole table, or one side of the split."""
    if pool not in POOLS:
        raise ValueError(f"unknown template pool {pool!r}; valid: {', '.join(POOLS)}")
    if pool == "paper":
        return _table(kind)
    chosen = getattr(template_set(kind), pool)
    if not chosen:
        raise ValueError(f"the paper gives no {pool} templates for {kind!r}")
    return chosen


def _table(kind: str) -> tuple[str, ...]:
    try:
        return PAPER_TABLES[kind]
    except KeyError:
        raise ValueError(
            f"unknown template kind {kind!r}; valid: {', '.join(KINDS)}"
        ) from None


def _dedupe(items: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """First occurrences in order, and the exact repeats dropped."""
    kept: list[str] = []
    dropped: list[str] = []
    for item in items:
        (dropped if item in kept else kept).append(item)
    return tuple(kept), tuple(dropped)
