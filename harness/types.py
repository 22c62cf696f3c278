"""The public types every method sees: Observation in, Action out.

An action is in pixels, per arm; the harness converts pixels to world points through the
camera and the depth image, once, for every method. An idle arm is `None`, explicitly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from harness.camera import Camera

if TYPE_CHECKING:  # a plan step reaches only the oracle; learners need not import tasks
    from tasks.plan import StepPlan

ARMS = ("left", "right")


@dataclass(frozen=True)
class PixelPickPlace:
    pick: tuple[float, float]  # (u, v) pixel
    place: tuple[float, float]  # (u, v) pixel


@dataclass(frozen=True)
class Action:
    """Pick/place per arm; `None` means that arm stays idle this step."""

    left: PixelPickPlace | None = None
    right: PixelPickPlace | None = None

    @classmethod
    def single(cls, pick: tuple[float, float], place: tuple[float, float]) -> Action:
        """A one-arm action (unimanual tasks act with the right arm)."""
        return cls(right=PixelPickPlace(tuple(map(float, pick)), tuple(map(float, place))))

    def arms(self) -> dict[str, PixelPickPlace]:
        return {name: pp for name in ARMS if (pp := getattr(self, name)) is not None}


@dataclass(frozen=True)
class Keyframe:
    """A past observation kept as context (BiFold uses the previous H=3)."""

    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    instruction: str


@dataclass(frozen=True)
class Privileged:
    """Simulator truth only the oracle may read."""

    keypoints_world: np.ndarray  # (K, 3) current keypoint positions
    step: StepPlan


@dataclass(frozen=True)
class Observation:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 metres
    mask: np.ndarray  # (H, W) bool
    camera: Camera
    instruction: str
    task: str
    step_index: int
    context: tuple[Keyframe, ...] = ()
    # Only what the method declares (harness.methods.base.Method): the subgoal frames for
    # `subgoal_frames` (Foldsformer), else (); simulator truth for `privileged` (the
    # oracle), else None
    subgoals: tuple[np.ndarray, ...] = ()
    privileged: Privileged | None = field(default=None, repr=False)
    # the episode's seed: a policy shared by many episodes (`Method.batched`) derives any
    # randomness from it and `step_index`, so its actions do not depend on the batching
    episode_seed: int = 0
