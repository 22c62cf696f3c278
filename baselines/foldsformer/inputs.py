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

The `paper` preset's official inputs (docs/foldsformer.md, "Against the official code")
are `config_frames`: the official ClothDataSet.preprocess values ("masked_depth": the
depth on the cloth, 0 on the table, as a camera at `depth_camera_m` sees it, in steps of
`depth_quantum_m`) and the official frame layout ("official": the episode's first frame,
then the frames after each step, stretched to the slots by repetition as eval.py's
frames_idx does, no slot empty).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from harness.types import Observation

__all__ = ["config_frames", "config_observation_frames", "frame_stack", "heights",
           "masked_depth", "observation_frames", "start_frame", "stretched"]

# unquantised, a height above this is cloth (a float-noise margin over the table)
TABLE_TOLERANCE_M = 1e-4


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


def masked_depth(depth: np.ndarray, eye_height: float, camera_m: float, quantum_m: float,
                 quantise: bool = True) -> np.ndarray:
    """(H, W) metric depth -> the official preprocessed frame (float32): the depth a camera
    `camera_m` above the table (0: this camera, `eye_height`) sees on the cloth, 0 on the
    table. With `quantum_m` and `quantise` the depth is truncated to its steps first, as the
    official uint8 PNGs (depth x 255) hold it, and cloth is what is nearer than the table's
    step (ClothDataSet.preprocess: the farthest value is the table); unquantised (eval.py's
    rendered current frame), cloth is a height over one step (eval.py's 0.646 m under its
    0.65 m camera), or over TABLE_TOLERANCE_M without steps."""
    d = np.asarray(depth, np.float64)
    h = np.clip(np.where(np.isfinite(d), eye_height - d, 0.0), 0.0, None)
    camera = camera_m or eye_height
    value = camera - h
    if quantum_m and quantise:
        value = np.floor(value / quantum_m) * quantum_m
        cloth = value < np.floor(camera / quantum_m) * quantum_m
    else:
        cloth = h > (quantum_m or TABLE_TOLERANCE_M)
    return np.where(cloth, value, 0.0).astype(np.float32)


def stretched(count: int, slots: int) -> list[int]:
    """The indices of `count` frames (the first frame and one after each step) that fill
    `slots` slots, repeating frames: ceil(k (count - 1) / (slots - 1)) for slot k, which
    is the official eval.py's frames_idx for each of its tasks (4 steps: 0 1 2 3 4;
    3 steps: 0 1 2 3 3; 2 steps: 0 1 1 2 2) and ends on the final goal."""
    steps = count - 1
    return [-(-k * steps // (slots - 1)) for k in range(slots)]


def start_frame(observation: Observation) -> np.ndarray:
    """The episode's first frame, the official layout's first subgoal slot: the current
    frame at step 0, else the oldest context keyframe when the context reaches back to
    step 0 (FoldsformerMethod.context_frames covers the longest episode). ValueError, one
    line, otherwise."""
    if observation.step_index == 0:
        return observation.depth
    if len(observation.context) == observation.step_index:
        return observation.context[0].depth
    raise ValueError(f"the official subgoal layout needs the episode's first frame: step "
                     f"{observation.step_index} carries {len(observation.context)} context "
                     f"keyframes, not {observation.step_index}")


def config_frames(config: Any, depth: np.ndarray, subgoals: Sequence[np.ndarray],
                  start: np.ndarray | None, eye_height: float, acting: bool = False
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(frames (config.frames, H, W), valid (config.frames - 1,)) for one step under a
    FoldsformerConfig's frame_value and subgoal_layout; `start` is the episode's first
    frame (the official layout's), and `acting` leaves the current frame unquantised (the
    official eval.py renders it; its subgoals are PNGs). Our defaults are `frame_stack`."""
    if config.frame_value == "height" and config.subgoal_layout == "steps":
        return frame_stack(depth, subgoals, eye_height, config.height_scale_m,
                           config.subgoal_slots)
    if config.subgoal_layout == "steps":
        slots = config.subgoal_slots
        _, valid = frame_stack(np.zeros_like(depth), subgoals, eye_height, 1.0, slots)
        chosen: list[np.ndarray | None] = [*subgoals, *[None] * (slots - len(subgoals))]
    else:
        if not subgoals:
            frame_stack(depth, subgoals, eye_height, 1.0, 1)  # its one-line refusal
        if len(subgoals) > config.subgoal_slots:
            raise ValueError(f"the episode has {len(subgoals)} subgoal frames; this model "
                             f"takes at most {config.subgoal_slots} (subgoal_slots)")
        if start is None:
            raise ValueError("the official subgoal layout needs the episode's first frame")
        sequence = [start, *subgoals]
        chosen = [sequence[i] for i in stretched(len(sequence), config.subgoal_slots + 1)]
        valid = np.ones(len(chosen), bool)

    def value(frame: np.ndarray, current: bool) -> np.ndarray:
        if config.frame_value == "height":
            return heights(frame, eye_height, config.height_scale_m)
        return masked_depth(frame, eye_height, config.depth_camera_m, config.depth_quantum_m,
                            quantise=not (acting and current))

    shape = np.shape(depth)
    frames = np.zeros((1 + len(chosen), *shape), np.float32)
    frames[0] = value(depth, True)
    for k, goal in enumerate(chosen, start=1):
        if goal is None:
            continue
        if np.shape(goal) != shape:
            raise ValueError(f"subgoal {k - 1} is {np.shape(goal)}, the frame {shape}")
        frames[k] = value(goal, False)
    return frames, valid


def config_observation_frames(observations: Sequence[Observation], config: Any
                              ) -> tuple[np.ndarray, np.ndarray]:
    """`observation_frames` under a FoldsformerConfig (`config_frames`, acting)."""
    official = config.subgoal_layout == "official"
    stacks = [config_frames(config, o.depth, list(o.subgoals),
                            start_frame(o) if official else None, o.camera.eye_height,
                            acting=True)
              for o in observations]
    return np.stack([f for f, _ in stacks]), np.stack([v for _, v in stacks])
