"""The builder gives, at every step of a demonstration, the observation evaluation gives.

For each task, a one-episode tiny dataset of the train split is compared field by field
with the observations the episode loop builds in a fresh process for the same plan, with
the subgoals evaluation would pass (the oracle reference's depth after each step, through
the reference cache's npz round trip). Every step is compared, the oracle-performed
(non-training) ones included, since they are the context of the steps after them.
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.camera import Camera
from harness.data import DemoDataset
from harness.demos import DemoConfig, generate_demos
from harness.protocol.demo_observations import demo_observation, recorded_oracle_observations
from harness.protocol.episodes import RolloutSpec, rollout
from harness.protocol.references import load_reference, reference_from_rollout, save_reference
from harness.sim.isolation import run_isolated
from harness.types import Observation
from tasks import expand_tasks, get_task

CONTEXT_FRAMES = 2  # fewer than the 4-step plans' history, so the window truncates


def _evaluation_observations(task: str, cache, tmp_path) -> list[Observation]:
    plan, camera, states = get_task(task).plan("train", 0), Camera(), str(cache / "states")
    reference = reference_from_rollout(run_isolated(
        rollout, RolloutSpec.oracle(plan, "tiny", camera, states)))
    save_reference(tmp_path / "reference.npz", reference)
    subgoals = tuple(load_reference(tmp_path / "reference.npz").depth_after)
    spec = RolloutSpec(plan=plan, sim_preset="tiny", camera=camera, state_cache=states,
                       subgoals=subgoals, context_frames=CONTEXT_FRAMES)
    return run_isolated(recorded_oracle_observations, spec)


def _assert_same_array(a: np.ndarray, b: np.ndarray, what: str) -> None:
    assert a.dtype == b.dtype, f"{what}: {a.dtype} vs {b.dtype}"
    assert np.array_equal(a, b), what


def assert_same_observation(built: Observation, given: Observation) -> None:
    """Every field but `privileged` (the recorder's oracle reads it; a learner gets None)."""
    where = f"{given.task} step {given.step_index}"
    for name in ("rgb", "depth", "mask"):
        _assert_same_array(getattr(built, name), getattr(given, name), f"{where} {name}")
    assert (built.camera, built.instruction, built.task, built.step_index,
            built.episode_seed) == (given.camera, given.instruction, given.task,
                                    given.step_index, given.episode_seed), where
    assert len(built.context) == len(given.context), f"{where} context length"
    for k, (a, b) in enumerate(zip(built.context, given.context, strict=True)):
        assert a.instruction == b.instruction, f"{where} context {k} instruction"
        for name in ("rgb", "depth", "mask"):
            _assert_same_array(getattr(a, name), getattr(b, name),
                               f"{where} context {k} {name}")
    assert len(built.subgoals) == len(given.subgoals), f"{where} subgoals length"
    for k, (a, b) in enumerate(zip(built.subgoals, given.subgoals, strict=True)):
        _assert_same_array(a, b, f"{where} subgoal {k}")
    assert built.privileged is None


@pytest.mark.slow
@pytest.mark.parametrize("task", expand_tasks("all"))
def test_builder_matches_evaluation_at_every_step(task, shared_cache, tmp_path):
    path = generate_demos(DemoConfig(task=task, episodes=1, sim_preset="tiny",
                                     cache_dir=shared_cache, progress=False))
    episode = DemoDataset(path).episode(0)
    given = _evaluation_observations(task, shared_cache, tmp_path)
    plan = get_task(task).plan("train", 0)
    assert [o.step_index for o in given] == [s.index for s in plan.steps]
    assert [s.training for s in episode.steps] == [s.method_acts for s in plan.steps]
    for k, obs in enumerate(given):
        assert_same_observation(demo_observation(episode, k, CONTEXT_FRAMES,
                                                 subgoal_frames=True), obs)
    if task == "corner":  # 4 steps: the last one's window holds steps 1 and 2 only
        assert [c.instruction for c in given[3].context] == [
            s.instruction for s in plan.steps[1:3]]


def test_builder_refuses_a_bad_step_or_window(shared_cache):
    path = generate_demos(DemoConfig(task="triangle", episodes=1, sim_preset="tiny",
                                     cache_dir=shared_cache, progress=False))
    episode = DemoDataset(path).episode(0)
    with pytest.raises(IndexError, match=r"step 2 out of range .* \(valid: 0\.\.1\)"):
        demo_observation(episode, 2, 3)
    with pytest.raises(ValueError, match="context_frames must be >= 0, got -1"):
        demo_observation(episode, 0, -1)
    first, last = demo_observation(episode, 0, 3), demo_observation(episode, 1, 0)
    assert first.context == () and last.context == ()
    assert first.subgoals == ()  # undeclared: a goal image reaches only a method that asks
    assert first.depth.dtype == np.float32 and first.mask.dtype == np.bool_
    assert first.rgb.dtype == np.uint8
    with_goals = demo_observation(episode, 0, 0, subgoal_frames=True)
    assert [g.dtype for g in with_goals.subgoals] == [np.float32] * 2


def test_evaluation_and_the_builder_share_one_function():
    import harness.protocol.episodes
    import harness.protocol.observations

    assert harness.protocol.episodes.observation_at is harness.protocol.observations.observation_at
