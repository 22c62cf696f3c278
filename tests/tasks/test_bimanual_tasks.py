"""The bimanual suite's plans: registration, determinism, splits, instructions, keypoints."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import tasks
from harness.sim.garments import make_cloth_mesh
from tasks import SPLITS, BimanualStepPlan, get_task, list_tasks
from tasks.bimanual.keypoints import KEYPOINT_UV
from tasks.bimanual.suite import HELD_OUT
from tasks.bimanual.templates import PAPER_TABLES, template_set
from tasks.registry import expand_tasks, register_task, task_suite

REPO = Path(__file__).resolve().parents[2]
BIMANUAL = ["bimanual_tshirt", "bimanual_trousers", "bimanual_skirt", "bimanual_top",
            "bimanual_towel"]
UNIMANUAL = ["corner", "triangle", "half", "tshirt", "trousers"]
SEEDS = range(40)


@pytest.fixture(scope="module")
def plans():
    return {(t, s): [get_task(t).plan(s, k) for k in SEEDS] for t in BIMANUAL for s in SPLITS}


def test_suites_keep_the_unimanual_lists_and_all():
    assert list_tasks() == UNIMANUAL
    assert list_tasks("bimanual") == BIMANUAL
    assert list_tasks(None) == UNIMANUAL + BIMANUAL
    assert expand_tasks("all") == tuple(UNIMANUAL)
    assert expand_tasks("all_bimanual") == tuple(BIMANUAL)  # one two-arm model's tasks
    assert expand_tasks("bimanual_top") == ("bimanual_top",)
    with pytest.raises(ValueError, match=r"valid tasks: .*all, all_bimanual"):
        expand_tasks("bimanual")
    assert {task_suite(t) for t in BIMANUAL} == {"bimanual"}
    assert task_suite("corner") == "unimanual"


def test_bad_suite_is_one_line():
    with pytest.raises(ValueError, match=r"unknown suite 'two'; valid suites: unimanual, "):
        register_task("x", suite="two")
    with pytest.raises(ValueError, match="valid suites"):
        list_tasks("two")


def test_plans_are_bimanual_steps_of_the_right_cloth(plans):
    for (task, _), ps in plans.items():
        kind = get_task(task).cloth_kind
        n = len(KEYPOINT_UV[kind])
        for p in ps:
            assert p.cloth.kind == kind and abs(p.cloth.rotation_deg) <= 30.0
            assert [s.index for s in p.steps] == list(range(len(p.steps)))
            for s in p.steps:
                assert isinstance(s, BimanualStepPlan)
                assert s.primitive == ("bimanual" if len(s.arms) == 2 else "one_arm")
                for arm in s.arms.values():
                    assert 0 <= arm.pick_keypoint < n and 0 <= arm.place_keypoint < n
                    assert arm.pick_keypoint != arm.place_keypoint


def test_plans_are_deterministic_and_differ_across_seeds(plans):
    for (task, split), ps in plans.items():
        again = [get_task(task).plan(split, k) for k in SEEDS]
        assert [p.to_dict() for p in ps] == [p.to_dict() for p in again]
        routes = {tuple((s.left, s.right) for s in p.steps) for p in ps}
        texts = {tuple(s.instruction for s in p.steps) for p in ps}
        clothes = {p.cloth for p in ps}
        assert len(clothes) == len(ps) and len(texts) >= len(ps) // 2, (task, split)
        choices = len(get_task(task).route_choices(split))  # type: ignore[attr-defined]
        assert len(routes) == min(choices, len(routes)) and len(routes) >= min(choices, 2)


def test_plans_are_the_same_in_a_fresh_process(plans):
    code = ("import json, tasks; print(json.dumps([tasks.get_task(t).plan(s, 3).to_dict() "
            f"for t in {BIMANUAL!r} for s in tasks.SPLITS]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout
    here = [plans[t, s][3].to_dict() for t in BIMANUAL for s in SPLITS]
    assert json.loads(out) == json.loads(json.dumps(here))


def test_splits_hold_out_the_location_pairs(plans):
    for (task, split), ps in plans.items():
        held = HELD_OUT[get_task(task).cloth_kind]
        for p in ps:
            pairs = [(s.pick_location, s.place_location) for s in p.steps]
            flags = [s.unseen_subtask for s in p.steps]
            assert flags == [pair in held for pair in pairs]
            if split in ("si", "usi"):
                assert not any(flags) and all(s.method_acts for s in p.steps)
            elif split == "ut":
                assert any(flags)
                assert [s.method_acts for s in p.steps] == flags
            else:  # train: a held-out step is never a demonstration
                assert [s.method_acts for s in p.steps] == [not f for f in flags]
            assert p.subtask == "+".join(dict.fromkeys(s.subtask for s in p.steps
                                                       if s.method_acts))
    for task in BIMANUAL:  # train draws the held-out routes too
        assert any(s.unseen_subtask for p in plans[task, "train"] for s in p.steps), task


def _matches(text: str, pool: tuple[str, ...]) -> bool:
    """`text` is one of `pool` filled, with or without the one-arm suffix."""
    for template in pool:
        body = re.sub(r"\\\{\w+\\\}", ".+", re.escape(template.removesuffix(".")))
        if re.fullmatch(body + r"( only using the (left|right) arm)?\.", text):
            return True
    return False


def test_instructions_are_filled_from_the_split_s_templates(plans):
    for (task, split), ps in plans.items():
        for p in ps:
            for s in p.steps:
                assert "{" not in s.instruction and "}" not in s.instruction
                one_arm = len(s.arms) == 1
                suffix = f" only using the {next(iter(s.arms))} arm." if one_arm else None
                assert s.instruction.endswith(suffix) if one_arm else \
                    "only using" not in s.instruction
                ts = template_set(s.template_kind)
                unseen = split == "usi" and bool(ts.unseen)
                assert s.seen_template is not unseen
                assert _matches(s.instruction, ts.unseen if unseen else ts.seen), s.instruction
                if s.template_kind != "sleeves":
                    garment = "towel" if task == "bimanual_towel" else p.cloth.kind
                    assert garment in s.instruction
                else:
                    assert s.subtask in (f"{w} sleeve" for w in ("left", "right"))


def test_every_table_is_used(plans):
    kinds = {s.template_kind for ps in plans.values() for p in ps for s in p.steps}
    assert kinds == set(PAPER_TABLES)


@pytest.mark.parametrize("kind", sorted(KEYPOINT_UV))
def test_keypoint_table_is_the_mesh_s_canonical_coordinates(kind):
    mesh = make_cloth_mesh(kind, 0.4, 0.3, 9)
    for k, uv in enumerate(KEYPOINT_UV[kind]):
        assert mesh.nocs[mesh.keypoints[k], :2].tolist() == pytest.approx(list(uv), abs=1e-9)


def test_describe_names_the_held_out_pairs():
    info = get_task("bimanual_trousers").describe()
    assert info["suite"] == "bimanual" and info["held_out_pairs"] == ["right -> left"]
    assert info["unseen_subtasks"] == ["right -> left"]
    assert tasks.get_task("bimanual_tshirt").describe()["routes"] == 36


def test_bimanual_planning_loads_nothing_heavy():
    """As tests/tasks/test_task_imports.py, for the bimanual suite's plans."""
    code = ("import json, sys, tasks\n"
            "for n in tasks.list_tasks('bimanual'):\n"
            "    for s in tasks.SPLITS:\n"
            "        tasks.get_task(n).plan(s, 0)\n"
            "print(json.dumps(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout
    heavy = ("harness", "baselines", "numpy", "torch", "pybullet", "zarr", "PIL")
    assert not [m for m in json.loads(out) if m.split(".")[0] in heavy]
