"""Algorithm 1 of the BiFold paper: one semantic location for the two pickers of an action.

"Determining semantic pick and place locations" (appendix, `alg:semantic_position_heuristics`).
Inputs: the left picker's (l_v, l_h) and the right picker's (r_v, r_h) words along
top-bottom and left-right, the action type ("pick" or "place"), and for "place" the pick's
common location s_pick. Output: a common location and, for a T-shirt's top, a sleeve flag.
Every branch carries a name (`Common.branch`) so tests and annotations can say which one
decided; the names follow the pseudo-code's nesting.

Where the pseudo-code is ambiguous or wrong, we follow the official implementation
(Barbany/bifold, `bifold/data/vr_folding_utils.py`, `get_text_location` and
`aggregate_text`), which the paper describes:

1. Vertical agreement only: the pseudo-code says "return h", but h is null in that branch;
   the official code returns the vertical word (`tb`). We return v.
2. One arm only (the paper appends "only using the {left/right} arm" to such actions but
   the pseudo-code assumes two pickers): the official `aggregate_text` lets a missing
   picker agree with the other one, so a one-arm action takes the agreeing branches with
   that arm's words. Pass None for both words of the idle arm.
3. No agreement on either axis in a "pick": the pseudo-code says "return null (raise
   error)"; the official code raises. We raise `NoCommonLocation` (a ValueError).
4. No agreement on either axis in a "place": "opposite location of s_pick". For a two-word
   s_pick ("top left") the official code takes the opposite word by word ("bottom right");
   so do we.
5. The sleeve branch needs the garment, which the pseudo-code's inputs leave out: we take
   it as an argument. "T-shirt" is our kind "tshirt" (our sleeveless "top" has no sleeves).
   The place of a sleeve action "is irrelevant": the official code does not label it, and
   `tasks.bimanual.annotate` does not ask for it.
6. The order of the four "place" tests is the pseudo-code's (same as h, same as v, opposite
   of h, opposite of v); s_pick is compared as a whole string, so a two-word s_pick only
   reaches the last branch, as in both.
"""

from __future__ import annotations

from dataclasses import dataclass

from tasks.bimanual.locations import (
    HORIZONTAL,
    OPPOSITE,
    VERTICAL,
    check_kind,
    check_location,
    check_word,
    opposite,
)

ACTIONS: tuple[str, ...] = ("pick", "place")
SLEEVED_KINDS: tuple[str, ...] = ("tshirt",)

# Branch names, in the pseudo-code's order.
PLACE_AVOID_H = "both/place/pick-is-h"  # s_pick = h -> v
PLACE_AVOID_V = "both/place/pick-is-v"  # s_pick = v -> h
PLACE_OPPOSITE_H = "both/place/pick-opposite-h"  # s_pick = opposite(h) -> h
PLACE_OPPOSITE_V = "both/place/pick-opposite-v"  # s_pick = opposite(v) -> v
PLACE_BOTH = "both/place/else"  # -> "v h"
PICK_SLEEVE = "both/pick/tshirt-top"  # -> h, sleeve flag
PICK_BOTH = "both/pick/else"  # -> "v h"
H_ONLY = "h-only"  # -> h
V_ONLY = "v-only"  # -> v (the pseudo-code's "h" is a typo, see the docstring)
NONE_PLACE = "none/place"  # -> opposite(s_pick)
NONE_PICK = "none/pick"  # -> error
BRANCHES: tuple[str, ...] = (
    PLACE_AVOID_H, PLACE_AVOID_V, PLACE_OPPOSITE_H, PLACE_OPPOSITE_V, PLACE_BOTH,
    PICK_SLEEVE, PICK_BOTH, H_ONLY, V_ONLY, NONE_PLACE, NONE_PICK,
)


class NoCommonLocation(ValueError):
    """The pickers of a pick share no axis: Algorithm 1 returns null ("raise error")."""


@dataclass(frozen=True)
class Common:
    """Algorithm 1's output: the common location, the sleeve flag, and the branch taken."""

    location: str
    sleeve: bool
    branch: str


def common_location(l_v: str | None, l_h: str | None, r_v: str | None, r_h: str | None,
                    action: str, garment: str, s_pick: str | None = None) -> Common:
    """Algorithm 1 (see the module docstring for the ambiguities and how they are resolved)."""
    _check_arm(l_v, l_h, "left")
    _check_arm(r_v, r_h, "right")
    if l_v is None and r_v is None:
        raise ValueError("an action needs at least one picker; both are None")
    check_word(action, ACTIONS, "action type")
    check_kind(garment)
    if action == "place":
        if s_pick is None:
            raise ValueError("a 'place' needs the pick's semantic location s_pick")
        check_location(s_pick)
    v = _agree(l_v, r_v)
    h = _agree(l_h, r_h)
    if h is not None:
        if v is not None:
            if action == "place":
                # Try to avoid the same pick and place location.
                if s_pick == h:
                    return Common(v, False, PLACE_AVOID_H)
                if s_pick == v:
                    return Common(h, False, PLACE_AVOID_V)
                if s_pick == OPPOSITE[h]:
                    return Common(h, False, PLACE_OPPOSITE_H)
                if s_pick == OPPOSITE[v]:
                    return Common(v, False, PLACE_OPPOSITE_V)
                return Common(f"{v} {h}", False, PLACE_BOTH)
            if garment in SLEEVED_KINDS and v == "top":
                return Common(h, True, PICK_SLEEVE)
            return Common(f"{v} {h}", False, PICK_BOTH)
        return Common(h, False, H_ONLY)
    if v is not None:
        return Common(v, False, V_ONLY)
    if action == "place":
        # Place vertices may be wrong (e.g. a sleeve laid over the bottom part).
        return Common(opposite(s_pick), False, NONE_PLACE)  # type: ignore[arg-type]
    raise NoCommonLocation(
        f"pickers share no semantic location: left ({l_v}, {l_h}), right ({r_v}, {r_h})"
    )


def _agree(a: str | None, b: str | None) -> str | None:
    """The shared word of two pickers; an idle picker (None) agrees with the other."""
    if a is None:
        return b
    if b is None:
        return a
    return a if a == b else None


def _check_arm(v: str | None, h: str | None, arm: str) -> None:
    if (v is None) != (h is None):
        raise ValueError(f"the {arm} picker needs both words or neither, got ({v}, {h})")
    if v is not None:
        check_word(v, VERTICAL, f"{arm} vertical location")
        check_word(h, HORIZONTAL, f"{arm} horizontal location")  # type: ignore[arg-type]
