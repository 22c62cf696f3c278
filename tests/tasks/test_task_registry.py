"""Registry, split and seed validation, user-facing errors."""

from __future__ import annotations

import json
from types import SimpleNamespace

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
    monkeypatch.setattr(registry_mod, "_SUITE", dict(registry_mod._SUITE))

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


# Real values of the seed rule: every random draw of every plan comes from these streams,
# so a change of the rule changes every dataset, reference and evaluation episode
# (tests/golden/ pins the plans themselves).
PINNED_STREAM_SEEDS = {
    ("corner", "train", 0): 3595773246403728583,
    ("corner", "si", 0): 3623578042045505217,
    ("triangle", "usi", 7): 4802534146478822118,
    ("half", "ut", 49): 7589442619393737764,
    ("tshirt", "train", 99): 1904460898360331449,
    ("trousers", "si", 3): 15403885452267269120,
}


def test_stream_seeds_are_pinned():
    assert {key: stream_seed(*key) for key in PINNED_STREAM_SEEDS} == PINNED_STREAM_SEEDS


def test_stream_seeds_are_split_specific_and_64_bit():
    seeds = {stream_seed(t, s, k) for t in EXPECTED for s in SPLITS for k in range(50)}
    assert len(seeds) == len(EXPECTED) * len(SPLITS) * 50
    assert all(0 <= seed < 2**64 for seed in seeds)
    assert max(seeds) >= 2**63  # all 64 bits are used, not a truncated hash


def test_public_api_works_as_the_package_docstring_shows(monkeypatch: pytest.MonkeyPatch):
    """tasks/__init__.py's example, through the exported names only."""
    namespace: dict = {}
    exec("from tasks import *", namespace)  # an exported name that is missing raises here
    api = SimpleNamespace(**{n: namespace[n] for n in tasks.__all__})
    assert sorted(tasks.__all__) == sorted(PUBLIC_NAMES)

    plan = api.get_task("corner").plan("ut", seed=3)
    assert isinstance(plan, api.EpisodePlan)
    assert (plan.task, plan.split, plan.seed) == ("corner", "ut", 3)
    assert isinstance(plan.cloth, api.ClothSetup) and plan.cloth.kind == "square"
    assert plan.steps and all(isinstance(s, api.StepPlan) for s in plan.steps)
    # ut: the method performs the held-out sub-task, the oracle the rest
    assert plan.method_steps() and all(s.unseen_subtask for s in plan.method_steps())
    assert api.get_task("corner").plan("ut", seed=3) == plan  # plans are pure functions
    assert api.list_tasks() == EXPECTED
    assert api.expand_tasks(api.ALL_TASKS) == tuple(EXPECTED)
    assert "train" not in api.TEST_SPLITS and set(api.TEST_SPLITS) < set(api.SPLITS)
    assert api.validate_split("usi") == "usi"
    assert api.stream_seed("corner", "train", 0) == PINNED_STREAM_SEEDS[("corner", "train", 0)]

    # a plugin task registered through the exported decorator is a task like the others
    monkeypatch.setattr(registry_mod, "_REGISTRY", dict(registry_mod._REGISTRY))
    monkeypatch.setattr(registry_mod, "_INSTANCES", {})
    monkeypatch.setattr(registry_mod, "_SUITE", dict(registry_mod._SUITE))

    @api.register_task("napkin")
    class Napkin:
        cloth_kind = "square"

        def plan(self, split: str, seed: int) -> tasks.EpisodePlan:
            return api.get_task("corner").plan(split, seed)

        def describe(self) -> dict:
            return {"name": "napkin"}

    task: tasks.Task = api.get_task("napkin")
    assert isinstance(task, Napkin) and api.expand_tasks(api.ALL_TASKS)[-1] == "napkin"
    assert task.plan("si", 0) == api.get_task("corner").plan("si", 0)


PUBLIC_NAMES = ["ALL_TASKS", "SPLITS", "TEST_SPLITS", "ClothSetup", "EpisodePlan", "StepPlan",
                "Task", "expand_tasks", "get_task", "list_tasks", "register_task",
                "stream_seed", "validate_split",
                # the bimanual suite (docs/bimanual.md), added without changing the above
                "SUITES", "ArmPlan", "BimanualStepPlan", "task_suite",
                "ALL_BIMANUAL_TASKS", "PSEUDO_TASKS"]
