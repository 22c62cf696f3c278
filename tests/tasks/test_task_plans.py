"""Episode plans: they build, reproduce, vary, respect the splits and say true things."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tasks import SPLITS, TEST_SPLITS, EpisodePlan, get_task, list_tasks
from tasks.cloth import ROTATION_RANGE_DEG
from tasks.frames import EDGE_DIRECTIONS, canonical_position, rectangle_mode

REPO = Path(__file__).resolve().parents[2]
TASKS = list_tasks()
PlanCache = dict[tuple[str, str], list[EpisodePlan]]


def templates(name: str, family: str, seen: bool) -> tuple[str, ...]:
    ts = get_task(name).templates[family]  # type: ignore[attr-defined]
    return ts.seen if seen else ts.unseen


def all_templates(name: str, seen: bool) -> tuple[str, ...]:
    fams = get_task(name).templates  # type: ignore[attr-defined]
    return tuple(t for f in fams for t in templates(name, f, seen))


# -- every plan builds and is well formed -------------------------------------------------------


@pytest.mark.parametrize("name", TASKS)
def test_plans_are_well_formed(name: str, plans: PlanCache) -> None:
    task = get_task(name)
    n_keypoints = 9 if task.cloth_kind in ("square", "rectangle") else 8
    lo, hi = ROTATION_RANGE_DEG[task.cloth_kind]
    for split in SPLITS:
        for seed, plan in enumerate(plans[name, split]):
            assert (plan.task, plan.split, plan.seed) == (name, split, seed)
            assert len(plan.steps) == task.num_steps  # type: ignore[attr-defined]
            assert plan.cloth.kind == task.cloth_kind
            assert lo <= plan.cloth.rotation_deg <= hi
            assert all(abs(s) <= 0.02 for s in plan.cloth.shift_m)
            if split != "train":  # Deng's evaluation rotates the cloth but never shifts it
                assert plan.cloth.shift_m == (0.0, 0.0)
            if split != "train":  # a train episode of a held-out choice may teach nothing
                assert plan.subtask and any(s.method_acts for s in plan.steps)
            for i, step in enumerate(plan.steps):
                assert step.index == i
                assert 0 <= step.pick_keypoint < n_keypoints
                assert 0 <= step.place_keypoint < n_keypoints
                assert step.pick_keypoint != step.place_keypoint
                assert step.gamma == task.gammas[i]  # type: ignore[attr-defined]
                assert step.primitive == task.primitives[i]  # type: ignore[attr-defined]
                assert "{" not in step.instruction and "}" not in step.instruction
                assert step.instruction.endswith(".")
            json.dumps(plan.to_dict())


def test_cloth_sizes(plans: PlanCache) -> None:
    for split in SPLITS:
        for p in plans["corner", split] + plans["triangle", split]:
            assert p.cloth.width_m == p.cloth.height_m and 0.28 <= p.cloth.width_m <= 0.375
        for p in plans["half", split]:
            assert 0.28 <= p.cloth.width_m <= 0.375
            assert 0.7 <= p.cloth.height_m / p.cloth.width_m <= 0.9
        for p in plans["tshirt", split]:
            assert 0.30 <= p.cloth.width_m <= 0.50
            assert 0.53 <= p.cloth.height_m / p.cloth.width_m <= 0.92
        for p in plans["trousers", split]:
            assert 0.22 <= p.cloth.width_m <= 0.26 and 0.22 <= p.cloth.height_m <= 0.38


def test_rectangle_rotations_cover_all_three_modes(plans: PlanCache) -> None:
    modes = {rectangle_mode(p.cloth.rotation_deg) for s in SPLITS for p in plans["half", s]}
    assert modes == {0, 1, 2}


# -- determinism and variety --------------------------------------------------------------------


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("split", SPLITS)
def test_same_seed_same_plan(name: str, split: str, plans: PlanCache) -> None:
    for seed in (0, 1, 17, 199):
        assert get_task(name).plan(split, seed) == plans[name, split][seed]


def test_plans_identical_in_a_fresh_process(plans: PlanCache) -> None:
    code = (
        "import json, tasks\n"
        "print(json.dumps([tasks.get_task(n).plan(s, 5).to_dict()"
        " for n in tasks.list_tasks() for s in tasks.SPLITS]))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO, env=env
    ).stdout
    here = [plans[n, s][5].to_dict() for n in TASKS for s in SPLITS]
    assert json.loads(out) == json.loads(json.dumps(here))


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("split", SPLITS)
def test_different_seeds_differ(name: str, split: str, plans: PlanCache) -> None:
    ps = plans[name, split]
    assert len({p.cloth for p in ps}) == len(ps)
    assert len({tuple(s.instruction for s in p.steps) for p in ps}) > len(ps) // 2


def test_train_and_test_never_share_an_episode(plans: PlanCache) -> None:
    for name in TASKS:
        train = {p.cloth for p in plans[name, "train"]}
        assert all(c.appearance_seed % 2 == 0 for c in train)
        for split in TEST_SPLITS:
            test = {p.cloth for p in plans[name, split]}
            assert all(c.appearance_seed % 2 == 1 for c in test)
            assert not train & test
            # the same integer seed in another split is another episode
            for a, b in zip(plans[name, "train"], plans[name, split], strict=True):
                assert a.cloth != b.cloth and a != b


# -- what each split contains -------------------------------------------------------------------


@pytest.mark.parametrize("name", TASKS)
def test_train_uses_only_seen_subtasks_and_templates(
    name: str, plans: PlanCache, match_template
) -> None:
    seen_t = all_templates(name, seen=True)
    for plan in plans[name, "train"]:
        for step in plan.steps:
            assert step.seen_template
            assert match_template(name, step.instruction, seen_t) is not None
            assert step.method_acts == (not step.unseen_subtask)
        for step in plan.method_steps():
            assert not step.unseen_subtask


def test_train_draws_held_out_choices_as_deng_does(plans: PlanCache) -> None:
    """Triangle, Half and Trousers choose their sub-task: train draws every choice, and a
    held-out choice's flagged steps are not demonstrations (its unflagged ones are)."""
    triangle = get_task("triangle")
    pairs = {"+".join(s.subtask for s in p.steps) for p in plans["triangle", "train"]}
    assert pairs == set(triangle.seen_subtasks) | set(triangle.unseen_subtasks)  # type: ignore[attr-defined]
    empty = [p for p in plans["triangle", "train"] if not p.method_steps()]
    assert empty and all(
        "+".join(s.subtask for s in p.steps) in triangle.unseen_subtasks  # type: ignore[attr-defined]
        for p in empty)
    assert any(s.subtask == "down" for p in plans["half", "train"] for s in p.steps)
    trousers = {p.steps[0].subtask: p for p in plans["trousers", "train"]}
    assert set(trousers) == {"left", "right"}
    right = trousers["right"]
    assert [s.method_acts for s in right.steps] == [False, False, True]  # waist step taught


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("split", ["si", "usi"])
def test_seen_task_splits(name: str, split: str, plans: PlanCache, match_template) -> None:
    want = all_templates(name, seen=split == "si")
    for plan in plans[name, split]:
        for step in plan.steps:
            assert step.method_acts == (not step.unseen_subtask)
            assert step.seen_template == (split == "si")
            assert match_template(name, step.instruction, want) is not None, step.instruction
        assert plan.method_steps()


@pytest.mark.parametrize("name", TASKS)
def test_usi_never_uses_a_seen_template(name: str, plans: PlanCache, match_template) -> None:
    seen = all_templates(name, seen=True)
    for plan in plans[name, "usi"]:
        for step in plan.steps:
            # hem / waist templates have no field, so a match would be an exact seen text
            assert match_template(name, step.instruction, seen) is None, step.instruction


@pytest.mark.parametrize("name", TASKS)
def test_ut_tests_exactly_the_held_out_steps(name: str, plans: PlanCache, match_template) -> None:
    task = get_task(name)
    seen_t = all_templates(name, seen=True)
    for plan in plans[name, "ut"]:
        assert any(s.unseen_subtask for s in plan.steps)
        for step in plan.steps:
            assert step.method_acts == step.unseen_subtask
            assert step.seen_template
            assert match_template(name, step.instruction, seen_t) is not None
        assert plan.subtask in task.unseen_subtasks  # type: ignore[attr-defined]


def test_per_task_ut_steps(plans: PlanCache) -> None:
    for p in plans["corner", "ut"]:
        assert [(s.pick_keypoint, s.subtask) for s in p.method_steps()] == [(8, "bottom_right")]
    for p in plans["triangle", "ut"]:
        assert p.subtask in ("top_right+bottom_right", "bottom_right+top_right")
        assert all(s.method_acts for s in p.steps)
    for p in plans["tshirt", "ut"]:
        assert [(s.pick_keypoint, s.place_keypoint) for s in p.method_steps()] == [(2, 3)]
    for p in plans["trousers", "ut"]:
        assert [(s.pick_keypoint, s.place_keypoint) for s in p.steps] == [(3, 0), (7, 4), (1, 5)]
        assert [s.method_acts for s in p.steps] == [True, True, False]
    for p in plans["half", "ut"]:
        acts = [s.method_acts for s in p.steps]
        mode = rectangle_mode(p.cloth.rotation_deg)
        assert acts == ([True, True, False] if mode == 0 else [False, False, True])
        assert p.subtask == "down"


def test_per_task_seen_splits(plans: PlanCache) -> None:
    for split in ("si", "usi"):
        for p in plans["corner", split]:
            oracle = [s.subtask for s in p.steps if not s.method_acts]
            assert oracle == ["bottom_right"]
        for p in plans["tshirt", split]:
            assert [s.subtask for s in p.steps if not s.method_acts] == ["left_sleeve"]
        for p in plans["trousers", split]:
            assert [(s.pick_keypoint, s.place_keypoint) for s in p.steps] == [
                (0, 3), (4, 7), (2, 6)
            ]
            assert all(s.method_acts for s in p.steps)
        for p in plans["triangle", split] + plans["half", split]:
            assert all(s.method_acts for s in p.steps)


# -- step sequences -----------------------------------------------------------------------------


def test_corner_sequences(plans: PlanCache, match_template) -> None:
    orders = set()
    words = get_task("corner").protocol["position_templates"]  # type: ignore[attr-defined]
    for split in SPLITS:
        for p in plans["corner", split]:
            assert sorted(s.pick_keypoint for s in p.steps) == [0, 2, 6, 8]
            assert {s.place_keypoint for s in p.steps} == {4}
            orders.add(tuple(s.subtask for s in p.steps))
            for s in p.steps:
                pool = all_templates("corner", s.seen_template)
                fields = match_template("corner", s.instruction, pool)
                assert fields["which"] in words[s.subtask]
    assert len(orders) == 24


def test_triangle_sequences(plans: PlanCache, match_template) -> None:
    task = get_task("triangle")
    words = task.protocol["position_templates"]  # type: ignore[attr-defined]
    opposite = {0: 8, 2: 6, 6: 2, 8: 0}
    families = set()
    for split in SPLITS:
        for p in plans["triangle", split]:
            for s in p.steps:
                assert opposite[s.pick_keypoint] == s.place_keypoint
                fields, fam = None, ""
                for fam in ("1", "2"):
                    pool = templates("triangle", fam, s.seen_template)
                    fields = match_template("triangle", s.instruction, pool)
                    if fields is not None:
                        break
                assert fields is not None, s.instruction
                families.add(fam)
                pick_word = fields.get("which") or fields["which1"]
                assert pick_word in words[s.subtask]
    assert families == {"1", "2"}


def _image_pos(kp: int, deg: float) -> tuple[float, float]:
    x, y = canonical_position(kp)
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return c * x - s * y, s * x + c * y


def _dot(a: tuple[float, float], b: tuple[float, float]) -> float:
    return a[0] * b[0] + a[1] * b[1]


def _mean(points: list[tuple[float, float]]) -> tuple[float, float]:
    return sum(p[0] for p in points) / len(points), sum(p[1] for p in points) / len(points)


def test_half_instructions_are_true_in_the_image(plans: PlanCache, match_template) -> None:
    words = get_task("half").protocol["position_templates"]  # type: ignore[attr-defined]
    for split in SPLITS:
        for p in plans["half", split]:
            a = p.cloth.rotation_deg
            corner_steps, point_step = p.steps[:2], p.steps[2]
            assert {s.subtask for s in corner_steps} == {corner_steps[0].subtask}
            assert all(s.pick_keypoint in (0, 2, 6, 8) for s in corner_steps)
            assert point_step.pick_keypoint in (3, 5)
            edge = corner_steps[0].subtask
            d = EDGE_DIRECTIONS[edge]
            # the picked edge faces the named image direction, its target edge the opposite
            picks = [_image_pos(s.pick_keypoint, a) for s in corner_steps]
            places = [_image_pos(s.place_keypoint, a) for s in corner_steps]
            assert _dot(_mean(picks), d) > 0.69 and _dot(_mean(places), d) < -0.69
            d = EDGE_DIRECTIONS[point_step.subtask]
            assert _dot(_image_pos(point_step.pick_keypoint, a), d) > 0.69
            assert _dot(_image_pos(point_step.place_keypoint, a), d) < -0.69
            for s in p.steps:
                fields = match_template(
                    "half", s.instruction, all_templates("half", s.seen_template)
                )
                assert (fields.get("which") or fields["which1"]) in words[s.subtask]


def test_tshirt_sequences(plans: PlanCache) -> None:
    firsts = set()
    for split in SPLITS:
        for p in plans["tshirt", split]:
            pairs = [(s.pick_keypoint, s.place_keypoint) for s in p.steps]
            assert sorted(pairs[:2]) == [(2, 3), (5, 4)]
            assert pairs[2:] == [(6, 0), (7, 1)]
            assert [s.subtask for s in p.steps[2:]] == ["hem", "hem"]
            firsts.add(pairs[0])
            side = {(2, 3): "left", (5, 4): "right"}
            for s in p.steps[:2]:
                assert side[(s.pick_keypoint, s.place_keypoint)] in s.instruction
    assert firsts == {(2, 3), (5, 4)}


def test_step_constants_from_protocol(plans: PlanCache) -> None:
    lift = {"corner": 0.1, "triangle": 0.1, "half": 0.125, "tshirt": 0.125, "trousers": 0.15}
    speed = {"corner": 1.0, "triangle": 1.0, "half": 1.2, "tshirt": 1.0, "trousers": 1.0}
    for name in TASKS:
        for s in plans[name, "si"][0].steps:
            assert s.lift_height_m == pytest.approx(lift[name])
            assert s.speed_scale == pytest.approx(speed[name])
    assert [s.gamma for s in plans["half", "si"][0].steps] == [0.9, 0.9, 1.0]
    assert [s.primitive for s in plans["half", "si"][0].steps] == ["multi", "multi", "single"]
