"""Algorithm 1 of the BiFold paper (`tasks.bimanual.heuristics`), branch by branch.

Each case names the branch it must take (the test id) and pins the output; the last test
checks that the cases reach every branch the module names, so a new branch needs a case.
"""

from __future__ import annotations

import pytest

from tasks.bimanual import heuristics as h
from tasks.bimanual.heuristics import BRANCHES, NoCommonLocation, common_location

# (branch, (l_v, l_h), (r_v, r_h), action, garment, s_pick, location, sleeve)
CASES = [
    # Both pickers agree on both axes, "place": avoid the pick's location.
    (h.PLACE_AVOID_H, ("bottom", "left"), ("bottom", "left"), "place", "skirt", "left",
     "bottom", False),
    (h.PLACE_AVOID_V, ("top", "right"), ("top", "right"), "place", "trousers", "top",
     "right", False),
    (h.PLACE_OPPOSITE_H, ("top", "left"), ("top", "left"), "place", "top", "right",
     "left", False),
    (h.PLACE_OPPOSITE_V, ("top", "left"), ("top", "left"), "place", "tshirt", "bottom",
     "top", False),
    (h.PLACE_BOTH, ("top", "left"), ("top", "left"), "place", "skirt", "bottom right",
     "top left", False),
    # a two-word pick equal to one of the place's words as a whole string only: no match
    (h.PLACE_BOTH, ("bottom", "left"), ("bottom", "left"), "place", "rectangle", "top left",
     "bottom left", False),
    # Both agree on both axes, "pick": a T-shirt's top is a sleeve, anything else "v h".
    (h.PICK_SLEEVE, ("top", "left"), ("top", "left"), "pick", "tshirt", None, "left", True),
    (h.PICK_SLEEVE, ("top", "right"), ("top", "right"), "pick", "tshirt", None, "right", True),
    (h.PICK_BOTH, ("bottom", "left"), ("bottom", "left"), "pick", "tshirt", None,
     "bottom left", False),
    (h.PICK_BOTH, ("top", "left"), ("top", "left"), "pick", "top", None, "top left", False),
    (h.PICK_BOTH, ("top", "right"), ("top", "right"), "pick", "trousers", None, "top right",
     False),
    # Agreement on one axis only: that axis's word, for a pick and for a place alike
    # (the paper's own example: top right + bottom right -> "right").
    (h.H_ONLY, ("top", "right"), ("bottom", "right"), "pick", "tshirt", None, "right", False),
    (h.H_ONLY, ("top", "left"), ("bottom", "left"), "place", "skirt", "right", "left", False),
    (h.H_ONLY, ("top", "left"), ("bottom", "left"), "place", "skirt", "left", "left", False),
    # the pseudo-code's "return h" here is a typo (h is null): the vertical word
    (h.V_ONLY, ("bottom", "left"), ("bottom", "right"), "pick", "tshirt", None, "bottom",
     False),
    (h.V_ONLY, ("top", "left"), ("top", "right"), "place", "trousers", "bottom", "top", False),
    # No agreement: a place takes the pick's opposite, word by word.
    (h.NONE_PLACE, ("top", "left"), ("bottom", "right"), "place", "tshirt", "bottom", "top",
     False),
    (h.NONE_PLACE, ("top", "right"), ("bottom", "left"), "place", "skirt", "bottom left",
     "top right", False),
    # One arm only: the idle picker agrees with the other (official `aggregate_text`).
    (h.PICK_SLEEVE, ("top", "left"), (None, None), "pick", "tshirt", None, "left", True),
    (h.PICK_BOTH, (None, None), ("bottom", "right"), "pick", "trousers", None,
     "bottom right", False),
    (h.PLACE_AVOID_V, (None, None), ("top", "right"), "place", "skirt", "top", "right",
     False),
    (h.PLACE_BOTH, ("bottom", "left"), (None, None), "place", "skirt", "top right",
     "bottom left", False),
]


def _id(case: tuple) -> str:
    branch, left, right, action, garment, s_pick, *_ = case
    arms = f"{'-'.join(map(str, left))}+{'-'.join(map(str, right))}"
    return f"{branch}:{garment}:{action}:{arms}" + (f":after-{s_pick}" if s_pick else "")


@pytest.mark.parametrize("case", CASES, ids=[_id(c) for c in CASES])
def test_algorithm_1_branch(case: tuple) -> None:
    branch, (l_v, l_h), (r_v, r_h), action, garment, s_pick, location, sleeve = case
    out = common_location(l_v, l_h, r_v, r_h, action, garment, s_pick)
    assert (out.location, out.sleeve, out.branch) == (location, sleeve, branch)


def test_place_avoid_v_differs_from_place_both() -> None:
    # Same pickers, only s_pick changes: each of the four place tests is what decides.
    args = ("top", "right", "top", "right", "place", "skirt")
    got = {s: common_location(*args, s_pick=s).location
           for s in ("right", "top", "left", "bottom", "top right", "bottom left")}
    assert got == {"right": "top", "top": "right", "left": "right", "bottom": "top",
                   "top right": "top right", "bottom left": "top right"}


def test_none_pick_raises() -> None:
    # branch none/pick: the pseudo-code's "return null (raise error)"
    with pytest.raises(NoCommonLocation, match=r"share no semantic location"):
        common_location("top", "left", "bottom", "right", "pick", "tshirt")


def test_every_branch_has_a_case() -> None:
    covered = {c[0] for c in CASES} | {h.NONE_PICK}
    assert covered == set(BRANCHES)


@pytest.mark.parametrize(("args", "match"), [
    (("middle", "left", "top", "left", "pick", "skirt"), r"'middle'.*top, bottom"),
    (("top", "centre", "top", "left", "pick", "skirt"), r"'centre'.*left, right"),
    (("top", "left", "top", "left", "drag", "skirt"), r"'drag'.*pick, place"),
    (("top", "left", "top", "left", "place", "skirt"), r"needs the pick"),
    (("top", "left", "top", "left", "pick", "dress"), r"'dress'.*square, rectangle, tshirt"),
    (("top", None, "top", "left", "pick", "skirt"), r"both words or neither"),
    ((None, None, None, None, "pick", "skirt"), r"at least one picker"),
])
def test_bad_input_is_a_one_line_error(args: tuple, match: str) -> None:
    with pytest.raises(ValueError, match=match) as info:
        common_location(*args)
    assert "\n" not in str(info.value)


def test_bad_s_pick_names_the_valid_locations() -> None:
    with pytest.raises(ValueError, match=r"'left top'.*<top\|bottom> <left\|right>"):
        common_location("top", "left", "top", "left", "place", "skirt", s_pick="left top")
