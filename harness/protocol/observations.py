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


def observation_at(now: Keyframe, camera: Camera, task: str, step_index: int,
                   episode_seed: int, history: list[Keyframe], context_frames: int,
                   subgoals: tuple[np.ndarray, ...], privileged: Privileged | None
                   ) -> Observation:
    """The observation of step `step_index`: `now`, the frame it acts on with its
    instruction, the last `context_frames` of the keyframes before it (oracle steps
    included, oldest first) and the subgoal frames.

    Evaluation and the demonstration datasets both build observations here, from plain
    fields that each side has (a rendered frame and its step plan; a recorded step), so a
    model trains on exactly what it will be given.
    """
    context = tuple(history[-context_frames:]) if context_frames > 0 else ()
    return Observation(
        rgb=now.rgb, depth=now.depth, mask=now.mask, camera=camera,
        instruction=now.instruction, task=task, step_index=step_index,
        context=context, subgoals=subgoals, privileged=privileged, episode_seed=episode_seed,
    )
