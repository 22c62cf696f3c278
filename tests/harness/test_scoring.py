"""A diverged rollout is recorded as such and its lost steps fail; never silently scored."""

from __future__ import annotations

import numpy as np

from harness.evaluation import score_episode
from harness.protocol.episodes import RolloutResult, StepOutcome
from harness.protocol.metrics import summarise_split
from harness.protocol.references import Reference
from tasks import get_task


def _outcome(index: int, positions: np.ndarray) -> StepOutcome:
    return StepOutcome(index=index, actor="method", instruction="", pick_px=(0.0, 0.0),
                       place_px=(0.0, 0.0), pick_world=(0.0, 0.0, 0.0),
                       place_world=(0.0, 0.0, 0.0), grasped=3, positions_before=positions,
                       positions_after=positions)


def test_diverged_rollout_is_reported_and_its_lost_steps_fail():
    plan = get_task("triangle").plan("si", 0)
    x = np.zeros((5, 3))
    reference = Reference(positions_after=np.stack([x, x]), depth_after=np.zeros((2, 1, 1)))
    result = RolloutResult(initial_positions=x, steps=[_outcome(0, x)],
                           diverged="simulation diverged (nan): ...", diverged_at_step=1)
    record = score_episode(plan, 0, result, reference, 0.0125)
    assert record["status"] == "diverged"
    assert [s["success"] for s in record["steps"]] == [True, False]
    assert record["steps"][1]["error_m"] is None
    stats = summarise_split([record])
    assert stats["diverged_episodes"] == 1 and stats["success_rate"] == 0.5


def test_diverged_reference_excludes_the_episode_and_says_so():
    plan = get_task("triangle").plan("si", 0)
    x = np.zeros((5, 3))
    reference = Reference(positions_after=np.zeros((0, 5, 3)), depth_after=np.zeros((0, 1, 1)),
                          diverged="simulation diverged (stretch): ...")
    record = score_episode(plan, 0, RolloutResult(x, []), reference, 0.0125)
    assert record["status"] == "reference_diverged" and record["steps"] == []
    assert summarise_split([record])["reference_diverged_episodes"] == 1
