"""`rollout`'s `after_act` hook watches the policy without changing the episode: the
heatmaps of `harness render` (harness/report/render_rollout.py) come through it, so the
pictured episode is the one `harness eval` scores."""

from __future__ import annotations

import dataclasses

import numpy as np

from harness.camera import Camera
from harness.protocol.episodes import RolloutResult, RolloutSpec, rollout
from harness.report.render_rollout import rollout_with_heatmaps
from harness.sim.isolation import run_isolated
from tasks import get_task


def _spec(shared_cache) -> RolloutSpec:
    return RolloutSpec(plan=get_task("corner").plan("si", 3), method="noop", sim_preset="tiny",
                       camera=Camera(width=64, height=64), keep_frames=True,
                       state_cache=str(shared_cache / "states"))


def _same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def test_the_hook_sees_every_method_step_and_the_heatmap_run_is_the_same_episode(
        shared_cache):
    spec = _spec(shared_cache)
    plain: RolloutResult = run_isolated(rollout, spec)
    watched, maps = run_isolated(rollout_with_heatmaps, spec)
    method_steps = [s.index for s in spec.plan.steps if s.method_acts]
    assert sorted(maps) == method_steps and set(maps.values()) == {None}
    assert plain.ok and _same(plain, watched)


def test_an_exception_in_the_hook_is_the_method_error_of_that_step(shared_cache):
    def broken(policy, observation):
        raise RuntimeError("hook failed")

    result = rollout(_spec(shared_cache), after_act=broken)
    first = next(s.index for s in _spec(shared_cache).plan.steps if s.method_acts)
    assert result.method_error is not None
    assert (result.method_error.type, result.method_error.step_index) == ("RuntimeError", first)
