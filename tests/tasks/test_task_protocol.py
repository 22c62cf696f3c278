"""The protocol file loads and its template lists are cleaned as documented."""

from __future__ import annotations

import pytest

from tasks.language import fill, template_fields
from tasks.protocol_data import (
    PROTOCOL_KEYS,
    raw_protocol,
    speed_scale,
    task_protocol,
    template_families,
    template_sets,
)

KEYS = sorted(PROTOCOL_KEYS.values())
CORNER_LEAK = "Create a fold from the {which} corner of the fabric towards the center."


def _norm(t: str) -> str:
    return " ".join(t.split()).casefold()


def test_protocol_has_the_five_tasks() -> None:
    assert set(raw_protocol()) == set(KEYS)


@pytest.mark.parametrize("key", KEYS)
def test_seen_and_unseen_templates_are_disjoint(key: str) -> None:
    sets = template_sets(key)
    all_seen = {_norm(t) for ts in sets.values() for t in ts.seen}
    for ts in sets.values():
        assert ts.seen and ts.unseen
        assert not all_seen & {_norm(t) for t in ts.unseen}, (key, ts.family)


@pytest.mark.parametrize("key", KEYS)
def test_lists_have_no_duplicates_and_keep_file_order(key: str) -> None:
    raw = task_protocol(key)
    for fam, ts in template_sets(key).items():
        for kind, cleaned in (("seen", ts.seen), ("unseen", ts.unseen)):
            assert len({_norm(t) for t in cleaned}) == len(cleaned)
            original = raw[f"{kind}_lang_templates{fam}"]
            assert list(cleaned) == sorted(cleaned, key=original.index)


def test_the_corner_leak_is_dropped_from_unseen_only() -> None:
    ts = template_sets("CornerFold")[""]
    assert CORNER_LEAK in task_protocol("CornerFold")["unseen_lang_templates"]
    assert ts.leaks_removed == (CORNER_LEAK,)
    assert CORNER_LEAK in ts.seen and CORNER_LEAK not in ts.unseen
    assert len(ts.unseen) == 3


def test_only_the_corner_template_leaks_in_the_shipped_file() -> None:
    leaks = {
        (key, fam): ts.leaks_removed
        for key in KEYS
        for fam, ts in template_sets(key).items()
        if ts.leaks_removed
    }
    assert leaks == {("CornerFold", ""): (CORNER_LEAK,)}


def test_known_duplicates_are_removed() -> None:
    corner = template_sets("CornerFold")[""]
    assert len(task_protocol("CornerFold")["seen_lang_templates"]) == 16
    assert len(corner.seen) == 10
    sleeve = template_sets("TshirtFold")["1"]
    assert sleeve.unseen == (
        "Fold the {which} sleeve towards the midpoint of the shirt.",
        "Bring the {which} sleeve to the center seam.",
        "Fold the {which} sleeve to the centerline of the shirt.",
    )
    assert sleeve.duplicates_removed == (
        "Fold the {which} sleeve to the centerline of the shirt.",
    )


@pytest.mark.parametrize("key", KEYS)
def test_template_fields_are_consistent_per_family(key: str) -> None:
    for ts in template_sets(key).values():
        fields = {template_fields(t) for t in ts.seen + ts.unseen}
        assert len({frozenset(f) for f in fields}) == 1, (key, ts.family, fields)
        (names,) = {frozenset(f) for f in fields}
        assert names <= {"which", "which1", "which2"}


def test_families() -> None:
    assert template_families("CornerFold") == ("",)
    for key in ("TriangleFold", "StraightFold", "TshirtFold", "TrousersFold"):
        assert template_families(key) == ("1", "2")


def test_speed_scales() -> None:
    assert speed_scale("StraightFold") == pytest.approx(1.2)
    for key in ("CornerFold", "TriangleFold", "TshirtFold", "TrousersFold"):
        assert speed_scale(key) == pytest.approx(1.0)


def test_raw_protocol_is_a_copy() -> None:
    data = raw_protocol()
    data["CornerFold"]["gammas"].append(99)
    assert task_protocol("CornerFold")["gammas"] == [0.9, 0.9, 0.9, 0.9]


def test_unknown_protocol_key() -> None:
    with pytest.raises(ValueError, match=r"'Nope'.*CornerFold"):
        task_protocol("Nope")


def test_fill_is_strict() -> None:
    assert fill("from {which1} to {which2}", {"which1": "a", "which2": "b"}) == "from a to b"
    assert fill("no field", {"which": "x"}) == "no field"
    with pytest.raises(KeyError):
        fill("the {which} corner", {})
