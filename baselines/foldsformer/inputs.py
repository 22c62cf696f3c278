"""What the network sees: the current depth and the subgoal frames as heights above the
table, in one fixed-size stack. Training (baselines/foldsformer/data.py) and acting
(baselines/foldsformer/learner.py) both build it here, so a model trains on exactly the
input it acts on.

    frames (1 + S, H, W) float32   slot 0 the current frame, slots 1..S the subgoals in
                                   step order (the depth after each step of the episode,
                                   the last one the final goal), zeros past the episode
    valid (S,) bool                which subgoal slots hold a frame

Heights, not depths: the camera looks straight down (harness/camera.py), so a pixel's
height above the table is `eye_height - depth`, 0 on the table. Foldsformer zeroed the
table in its depth images with a mask for the same reason; a subgoal frame comes with no
mask, and the height needs none. Numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from harness.types import Observation

__all__ = ["frame_stack", "heights", "observation_frames"]


def heights(depth: np.ndarray, eye_height: float, scale_m: float) -> np.ndarray:
    """(H, W) metric depth -> height above the table / `scale_m` (float32, >= 0; a
    non-finite depth, a ray that hit nothing, reads as the table)."""
    d = np.asarray(depth, np.float64)
    h = np.where(np.isfinite(d), eye_height - d, 0.0)
    return (np.clip(h, 0.0, None) / scale_m).astype(np.float32)


def frame_stack(depth: np.ndarray, subgoals: Sequence[np.ndarray], eye_height: float,
                scale_m: float, slots: int) -> tuple[np.ndarray, np.ndarray]:
    """(frames, valid) for one step (module docstring). ValueError, one line, for no
    subgoals, more than `slots` of them, or a subgoal of another size than the frame."""
    if not subgoals:
        raise ValueError("Foldsformer needs the subgoal frames of the episode "
                         "(Observation.subgoals, the oracle reference's depth after each "
                         "step) and got none")
    if len(subgoals) > slots:
        raise ValueError(f"the episode has {len(subgoals)} subgoal frames; this model "
                         f"takes at most {slots} (subgoal_slots)")
    shape = np.shape(depth)
    frames = np.zeros((1 + slots, *shape), np.float32)
    frames[0] = heights(depth, eye_height, scale_m)
    for k, goal in enumerate(subgoals, start=1):
        if np.shape(goal) != shape:
            raise ValueError(f"subgoal {k - 1} is {np.shape(goal)}, the frame {shape}")
        frames[k] = heights(goal, eye_height, scale_m)
    return frames, np.arange(slots) < len(subgoals)


def observation_frames(observations: Sequence[Observation], scale_m: float, slots: int
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(frames (B, 1 + S, H, W), valid (B, S)) of observations, as training samples hold
    them."""
    stacks = [frame_stack(o.depth, list(o.subgoals), o.camera.eye_height, scale_m, slots)
              for o in observations]
    return np.stack([f for f, _ in stacks]), np.stack([v for _, v in stacks])
