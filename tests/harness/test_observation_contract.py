"""What a method sees, through a real evaluation (tiny preset): only what it declares
(`Method.subgoal_frames`, `Method.privileged`; README, "What each method sees"), at most H
keyframes in order with the oracle's steps among them, subgoals that line up with the steps
for a method that asks for them, and exact pixel-to-world lifting."""

from __future__ import annotations

import numpy as np
import pytest

from harness.camera import Camera
from harness.evaluation import EvalConfig, _spec, evaluate
from harness.methods.base import Method, Policy
from harness.methods.registry import register_method
from harness.protocol.actions import pixel_to_surface
from harness.protocol.references import load_reference, reference_path, reference_spec
from harness.types import Action, Observation
from tasks import get_task

SEEN: list[Observation] = []


class _Recorder(Policy):
    def act(self, observation: Observation) -> Action:
        SEEN.append(observation)
        rows, cols = np.nonzero(observation.mask)
        return Action.single((cols.mean() + 0.5, rows.mean() + 0.5), (112.0, 112.0))


@register_method("test_recorder")
class _RecorderMethod(Method):
    """A plugin that declares two context frames and nothing else."""

    context_frames = 2

    def build(self, config, seed) -> Policy:
        return _Recorder()


@register_method("test_goal_recorder")
class _GoalRecorderMethod(_RecorderMethod):
    """The same plugin, declaring the subgoal frames (as Foldsformer does)."""

    subgoal_frames = True


def _record(method: str, splits: tuple[str, ...], out, cache) -> list[Observation]:
    SEEN.clear()
    summary = evaluate(EvalConfig(method=method, task="corner", splits=splits, episodes=1,
                                  sim_preset="tiny", out=out, cache_dir=cache,
                                  progress=False))
    assert all(s["method_error_episodes"] == 0 for s in summary["splits"].values())
    return list(SEEN)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, shared_cache):
    """The undeclared recorder on every test split: (plan of si, observations by split)."""
    seen = {split: _record("test_recorder", (split,), tmp_path_factory.mktemp(split),
                           shared_cache) for split in ("si", "usi", "ut")}
    return get_task("corner").plan("si", 0), seen


@pytest.fixture(scope="module")
def goal_recorded(tmp_path_factory, shared_cache):
    config = EvalConfig(method="test_goal_recorder", task="corner", splits=("si",),
                        episodes=1, sim_preset="tiny", out=tmp_path_factory.mktemp("goals"),
                        cache_dir=shared_cache, progress=False)
    seen = _record(config.method, config.splits, config.out, shared_cache)
    plan = get_task("corner").plan("si", 0)
    reference = load_reference(reference_path(shared_cache, reference_spec(_spec(config,
                                                                                 plan))))
    return plan, seen, reference


def test_an_undeclared_plugin_finds_no_subgoals_and_no_privileged_data_on_any_split(
        recorded):
    _, seen = recorded
    for split, observations in seen.items():
        assert observations, f"{split}: the method never acted"
        for obs in observations:
            assert obs.subgoals == (), f"{split} step {obs.step_index}: subgoals reached it"
            assert obs.privileged is None, f"{split} step {obs.step_index}: simulator truth"


def test_context_holds_at_most_h_previous_keyframes_in_order_oracle_steps_included(recorded):
    plan, by_split = recorded
    seen = by_split["si"]
    by_step = {obs.step_index: obs for obs in seen}
    oracle_steps = [s.index for s in plan.steps if not s.method_acts]
    assert oracle_steps, "corner si: the oracle performs the held-out corner"
    for obs in seen:
        k = obs.step_index
        assert len(obs.context) == min(k, 2)
        expected = [plan.steps[i].instruction for i in range(max(0, k - 2), k)]
        assert [frame.instruction for frame in obs.context] == expected
        for frame, i in zip(obs.context, range(max(0, k - 2), k), strict=True):
            if i in by_step:  # the frame the method saw at that step, bit for bit
                assert np.array_equal(frame.rgb, by_step[i].rgb)
                assert np.array_equal(frame.depth, by_step[i].depth)
    assert any(i in oracle_steps for obs in seen
               for i in range(max(0, obs.step_index - 2), obs.step_index))


def test_a_declared_method_gets_subgoals_that_line_up_with_the_steps(goal_recorded):
    plan, seen, reference = goal_recorded
    assert seen and all(obs.privileged is None for obs in seen)
    for obs in seen:
        assert len(obs.subgoals) == len(plan.steps)
        for k, goal in enumerate(obs.subgoals):  # the oracle's depth after step k
            assert np.array_equal(goal, reference.depth_after[k])
    first = seen[0]
    assert first.episode_seed == plan.seed and first.task == "corner"


def test_pixel_to_world_lifting_is_exact_on_a_known_depth_image():
    camera = Camera()
    depth = np.full((camera.height, camera.width), camera.eye_height, np.float32)
    depth[100:140, 60:90] = camera.eye_height - 0.05  # a 5 cm block
    for pixel, height in [((75.5, 120.5), 0.05), ((10.5, 200.5), 0.0), ((112.0, 112.0), 0.0)]:
        point = pixel_to_surface(camera, depth, pixel)
        assert point[2] == pytest.approx(height, abs=1e-6)
        assert np.allclose(camera.world_to_pixel(point), pixel, atol=1e-6)
    # the image centre looks straight down at the origin
    assert np.allclose(pixel_to_surface(camera, depth, (112.0, 112.0))[:2], 0.0, atol=1e-9)
