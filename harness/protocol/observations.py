"""The one function that builds a step's `Observation`, shared by evaluation and training.

It lives apart from `harness.protocol.episodes` (the episode loop, which imports the simulator and
the method registry) so that the demonstration-side builder, `harness.protocol.demo_observations`,
and the learners' datasets can build observations without loading the protocol. The
episode loop imports it from here, so both sides run the same lines (docs/architecture.md,
"The data path": one function turns a demonstration step into the exact `Observation`
evaluation gives).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from harness.types import Keyframe, Observation, Privileged

if TYPE_CHECKING:
    from harness.camera import Camera
    from harness.sim.protocol import RenderedFrame
    from tasks.plan import EpisodePlan, StepPlan


def observation_at(frame: RenderedFrame, camera: Camera, step: StepPlan, plan: EpisodePlan,
                   history: list[Keyframe], context_frames: int,
                   subgoals: tuple[np.ndarray, ...], privileged: Privileged | None
                   ) -> Observation:
    """The observation of `step`: the frame it acts on, the last `context_frames` of the
    keyframes before it (oracle steps included, oldest first) and the subgoal frames.

    Evaluation and the demonstration datasets both build observations here, so a model
    trains on exactly what it will be given.
    """
    context = tuple(history[-context_frames:]) if context_frames > 0 else ()
    return Observation(
        rgb=frame.rgb, depth=frame.depth, mask=frame.mask, camera=camera,
        instruction=step.instruction, task=plan.task, step_index=step.index,
        context=context, subgoals=subgoals, privileged=privileged, episode_seed=plan.seed,
    )
