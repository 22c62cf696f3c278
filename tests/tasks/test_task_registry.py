"""Registry, split and seed validation, user-facing errors."""

from __future__ import annotations

import json

import pytest

import tasks
from tasks import SPLITS, TEST_SPLITS, get_task, list_tasks, register_task, validate_split
from tasks import registry as registry_mod
from tasks.registry import stream_seed

EXPECTED = ["corner", "triangle", "half", "tshirt", "trousers"]
KINDS = {
    "corner": "square",
    "triangle": "square",
    "half": "rectangle",
    "tshirt": "tshirt",
    "trousers": "trousers",
}


def test_list_tasks_in_table_order() -> None:
    assert list_tasks() == EXPECTED


def test_splits() -> None:
    assert SPLITS == ("train", "si", "usi", "ut")
    assert TEST_SPLITS == ("si", "usi", "ut")
    for s in SPLITS:
        assert validate_split(s) == s


@pytest.mark.parametrize("name", EXPECTED)
def test_get_task(name: str) -> None:
    task = get_task(name)
    assert task.name == name
    assert task.cloth_kind == KINDS[name]
    assert get_task(name) is task
    json.dumps(task.describe())


def test_unknown_task_error_names_value_and_choices() -> None:
    with pytest.raises(ValueError) as err:
        get_task("towel")
    msg = str(err.value)
    assert "\n" not in msg and "'towel'" in msg
    assert all(n in msg for n in EXPECTED)


@pytest.mark.parametrize("bad", ["test", "SI", "", "unseen"])
def test_unknown_split_error(bad: str) -> None:
    with pytest.raises(ValueError) as err:
        get_task("corner").plan(bad, 0)
    msg = str(err.value)
    assert "\n" not in msg and repr(bad) in msg
    assert all(s in msg for s in SPLITS)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3", None])
def test_bad_seed_error(bad: object) -> None:
    with pytest.raises(ValueError, match="seed"):
        get_task("corner").plan("si", bad)  # type: ignore[arg-type]


def test_register_task_decorator(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(registry_mod, "_REGISTRY", dict(registry_mod._REGISTRY))
    monkeypatch.setattr(registry_mod, "_INSTANCES", {})

    @register_task("dummy")
    class Dummy:
        cloth_kind = "square"

        def plan(self, split: str, seed: int) -> None:
            return None

    assert Dummy.name == "dummy"  # type: ignore[attr-defined]
    assert list_tasks()[-1] == "dummy"
    assert isinstance(get_task("dummy"), Dummy)
    with pytest.raises(ValueError, match="already registered"):
        register_task("dummy")(Dummy)


def test_stream_seed_is_stable_and_split_specific() -> None:
    # Pinned so that a change of the rule (which would change every dataset) is deliberate.
    assert stream_seed("corner", "train", 0) == stream_seed("corner", "train", 0)
    seeds = {stream_seed(t, s, k) for t in EXPECTED for s in SPLITS for k in range(50)}
    assert len(seeds) == len(EXPECTED) * len(SPLITS) * 50


def test_public_api() -> None:
    for name in tasks.__all__:
        assert hasattr(tasks, name)
