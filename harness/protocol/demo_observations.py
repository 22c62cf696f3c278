"""A demonstration step as the exact `Observation` evaluation would give at that step.

Training and acting both go through `harness.protocol.observations.observation_at`, the function the
episode loop (`harness.protocol.episodes.run_episode`) builds every observation with: here it gets
the demonstration's recorded frames in the same roles, so a model trains on the inputs it
will be given (docs/architecture.md, "The data path"):

    frame      step k's frame before its action
    context    the keyframes of steps 0..k-1 (frame before, instruction), oracle steps
               included, the last `context_frames` of them, oldest first
    subgoals   for a method that declares them (`Method.subgoal_frames`), the depth
               after each step of the episode (step k+1's frame, then the final frame):
               what evaluation's oracle reference gives (`harness.protocol.references`), since a
               training demonstration is the oracle's own rollout; otherwise none
    privileged None (a learner never sees simulator truth)

This module imports no simulator: a learner's dataset may use it.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Any

from harness.camera import Camera
from harness.data.episode import DemoEpisode
from harness.protocol.observations import observation_at
from harness.types import Keyframe, Observation

if TYPE_CHECKING:
    from harness.protocol.episodes import RolloutSpec


def demo_observation(episode: DemoEpisode, step: int, context_frames: int,
                     subgoal_frames: bool = False) -> Observation:
    """The observation evaluation gives at step `step` of `episode`, with the previous
    `context_frames` keyframes (a method's `Method.context_frames`; 0 for none) and, with
    `subgoal_frames` (`Method.subgoal_frames`), the episode's subgoal frames."""
    if not 0 <= step < episode.num_steps:
        raise IndexError(f"step {step} out of range for an episode of {episode.num_steps} "
                         f"steps (valid: 0..{episode.num_steps - 1})")
    if context_frames < 0:
        raise ValueError(f"context_frames must be >= 0, got {context_frames}")
    now = episode.steps[step]
    history = [Keyframe(s.rgb, s.depth, s.mask, s.instruction) for s in episode.steps[:step]]
    subgoals = tuple(episode.depth_after()) if subgoal_frames else ()
    return observation_at(Keyframe(now.rgb, now.depth, now.mask, now.instruction),
                          Camera(**episode.camera), episode.task, now.index,
                          int(episode.seed), history, context_frames, subgoals, None)


def recorded_oracle_observations(spec: RolloutSpec) -> list[Observation]:
    """Every observation the episode loop builds in the oracle's rollout of `spec`, in step
    order: what evaluation gives a method at each step (the tests compare the builder with
    it). Run it in a fresh process (`harness.sim.isolation.run_isolated`).

    Every step is routed through the loop's method path (`method_acts` set on all steps)
    with a privileged oracle acting there, so the cloth moves exactly as in the all-oracle
    rollout while each step's observation passes through our hands; `method_acts` only
    decides who acts and whether the observation carries `privileged`, which a learner
    never gets (the builder gives None).
    """
    from harness.methods.oracle import OraclePolicy
    from harness.protocol.episodes import run_episode

    every_step = replace(spec.plan, steps=tuple(replace(s, method_acts=True)
                                                for s in spec.plan.steps))
    oracle, seen = OraclePolicy(), []

    def act(obs: Observation) -> Any:
        seen.append(obs)
        return oracle.act(obs)

    result = run_episode(replace(spec, plan=every_step), act, privileged=True)
    if not result.ok:
        raise RuntimeError(f"the oracle's rollout of {spec.plan.task}/{spec.plan.seed} "
                           f"failed: {result.diverged or result.method_error}")
    return seen
