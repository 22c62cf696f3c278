"""The bimanual suite end to end on the real simulator (tiny preset): the two-arm oracle,
Table III's IoU success, the protocol's arm checks and two-arm demonstrations."""

from __future__ import annotations

import numpy as np
import pytest

from harness.camera import Camera
from harness.cli import main
from harness.data import DemoDataset
from harness.evaluation import EvalConfig, evaluate, score_episode
from harness.protocol.action_checks import check_action, task_max_arms
from harness.protocol.episodes import RolloutResult, StepOutcome
from harness.protocol.metrics import IOU_SUCCESS_THRESHOLD, step_success, success_rule
from harness.protocol.references import Reference
from harness.types import Action, PixelPickPlace
from tasks import get_task, list_tasks

SPLITS = ("si", "usi", "ut")


@pytest.mark.slow
@pytest.mark.parametrize("task", list_tasks("bimanual"))
def test_oracle_scores_itself_fully_on_every_split(task, tmp_path, shared_cache):
    summary = evaluate(EvalConfig(method="oracle", task=task, out=tmp_path / "run",
                                  splits=SPLITS, episodes=1, seed=0, sim_preset="tiny",
                                  cache_dir=shared_cache, progress=False))
    for split in SPLITS:
        stats = summary["splits"][split]
        assert stats["steps"] > 0 and stats["method_steps"] > 0, split
        assert stats["success_rate"] == 1.0, (split, stats)
        assert stats["mean_error_m"] == 0.0 and stats["mask_iou"] == 1.0, (split, stats)
        assert stats["diverged_episodes"] == 0


def _outcome(index: int, mask: np.ndarray, positions: np.ndarray) -> StepOutcome:
    return StepOutcome(index=index, actor="method", instruction="", pick_px=(1.0, 1.0),
                       place_px=(2.0, 2.0), pick_world=(0, 0, 0), place_world=(0, 0, 0),
                       grasped=1, positions_before=positions, positions_after=positions,
                       mask_after=mask)


def test_a_bimanual_step_succeeds_by_iou_not_by_error():
    """Table III: IoU >= 0.8 succeeds whatever the vertex error; below it fails."""
    plan = get_task("bimanual_towel").plan("si", 0)
    reference_mask = np.zeros((10, 10), bool)
    reference_mask[:, :5] = True  # 50 pixels
    close = reference_mask.copy()
    close[:, 5] = True  # IoU 50 / 60 = 0.83
    far = reference_mask.copy()
    far[:, 5:7] = True  # IoU 50 / 70 = 0.71
    n = 4
    ref = Reference(positions_after=np.zeros((len(plan.steps), n, 3)),
                    depth_after=np.zeros((len(plan.steps), 1, 1), np.float32),
                    mask_after=np.stack([reference_mask] * len(plan.steps)))
    moved = np.full((n, 3), 0.05)  # 8.7 cm from the reference: fails Deng's 1.25 cm
    steps = [_outcome(0, close, moved)] + [_outcome(i, far, np.zeros((n, 3)))
                                           for i in range(1, len(plan.steps))]
    record = score_episode(plan, 0, RolloutResult(np.zeros((n, 3)), steps), ref, 0.0125)
    first, second = record["steps"][:2]
    assert first["success"] and first["error_m"] > 0.0125 and first["success_rule"] == "iou"
    assert not second["success"] and second["error_m"] == 0.0
    assert second["mask_iou"] < IOU_SUCCESS_THRESHOLD < first["mask_iou"]


def test_success_rules():
    assert success_rule(get_task("bimanual_top").plan("si", 0).steps[0]) == "iou"
    assert success_rule(get_task("tshirt").plan("si", 0).steps[0]) == "error"
    assert step_success("iou", 1.0, 0.8, 0.0125) and not step_success("iou", 0.0, None, 1.0)
    assert step_success("error", 0.01, 0.0, 0.0125) and not step_success("error", None, 1, 1)
    with pytest.raises(ValueError, match="unknown success rule 'x'; valid: error, iou"):
        step_success("x", 0.0, 1.0, 0.0125)


def test_bimanual_tasks_allow_two_arms_and_unimanual_ones_one():
    both = Action(left=PixelPickPlace((1.0, 1.0), (2.0, 2.0)),
                  right=PixelPickPlace((3.0, 3.0), (4.0, 4.0)))
    camera = Camera()
    assert task_max_arms("bimanual_tshirt") == 2 and task_max_arms("tshirt") == 1
    assert task_max_arms("a_plugin_task") == 1
    assert check_action(both, camera, task_max_arms("bimanual_tshirt")) is None
    assert check_action(both, camera, task_max_arms("tshirt")).failure == "second_arm"


@pytest.mark.slow
def test_demos_of_a_bimanual_task_have_both_arms(tmp_path, shared_cache):
    out = tmp_path / "demos"
    code = main(["demos", "--task", "bimanual_tshirt", "--preset", "tiny", "--episodes", "2",
                 "--cache", str(shared_cache), "--out", str(out), "--no-progress",
                 "--workers", "1"])
    assert code == 0
    data = DemoDataset(out)
    data.verify_files()
    episodes = list(data.episodes())
    assert len(episodes) == 2
    two_arm = 0
    camera = Camera()
    for e, episode in enumerate(episodes):
        plan = get_task("bimanual_tshirt").plan("train", e)
        assert episode.task == "bimanual_tshirt" and episode.num_steps == len(plan.steps)
        for step, planned in zip(episode.steps, plan.steps, strict=True):
            assert step.instruction == planned.instruction
            assert step.arms == tuple(planned.arms)
            assert step.training == planned.method_acts
            for arm in step.arms:
                row = ("left", "right").index(arm)
                pick_px = camera.world_to_pixel(step.arm_pick_world[row])
                assert np.allclose(pick_px, step.arm_pick_px[row], atol=0.5)
            two_arm += len(step.arms) == 2
    assert two_arm > 0


def test_the_episode_pictures_script_draws_both_arms():
    """docs/bimanual_episodes.py on one tiny towel episode: a panel per step and the end."""
    import importlib.util
    from pathlib import Path

    from harness.protocol.episodes import RolloutSpec, rollout
    from harness.sim.isolation import run_isolated

    path = Path(__file__).resolve().parents[2] / "docs" / "bimanual_episodes.py"
    spec = importlib.util.spec_from_file_location("bimanual_episodes", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    plan = get_task("bimanual_towel").plan("si", 0)
    camera = Camera(width=96, height=96)
    result = run_isolated(rollout, RolloutSpec.oracle(plan, "tiny", camera, None))
    strip = module.episode_strip("bimanual_towel", result, [s.instruction for s in plan.steps])
    panels = len(plan.steps) + 1
    assert strip.width == panels * module.PANEL + 4 * (panels - 1)
    pixels = np.asarray(strip)
    first = pixels[:module.PANEL, :module.PANEL].reshape(-1, 3)
    for colour in module.ARM_COLOURS.values():  # both arms act in the towel's first fold
        assert (first == colour).all(axis=1).any(), colour
