"""The protocol's refusals: actions a method returns that the harness must not execute.

A refused action is never converted or simulated. The step is recorded as a failed
method step whose `failure` names the reason, and the episode goes on from the unchanged
cloth. Executing such actions would let a method score points it did not earn: an
off-image pick grasps nothing, and that no-op is close enough to the reference after a
small oracle step to pass; a second arm on a unimanual task does twice the work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

from harness.camera import Camera
from harness.types import Action

# failure codes, as they appear in the `failure` field of a step record
NOT_AN_ACTION = "not_an_action"
NO_ARM = "no_arm"
SECOND_ARM = "second_arm"
NON_FINITE = "non_finite"
OFF_IMAGE = "off_image"
FAILURES = (NOT_AN_ACTION, NO_ARM, SECOND_ARM, NON_FINITE, OFF_IMAGE)


@dataclass(frozen=True)
class Refusal:
    failure: str  # one of FAILURES
    detail: str  # one line for people


def _pixel(value: object) -> tuple[float, float] | None:
    """`value` as a (u, v) pair of real numbers, or None when it is not one."""
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        return None
    if not all(isinstance(c, Real) and not isinstance(c, bool) for c in value):
        return None
    return float(value[0]), float(value[1])


def task_max_arms(task: str) -> int:
    """How many arms a task's steps may move: two in the bimanual suite (docs/bimanual.md),
    one otherwise (a task the registry does not know, a plugin's, is unimanual)."""
    from tasks.registry import task_suite

    try:
        return 2 if task_suite(task) == "bimanual" else 1
    except ValueError:
        return 1


def check_action(action: object, camera: Camera, max_arms: int = 1) -> Refusal | None:
    """None when `action` may be executed, else why it is refused.

    Pixels must be finite and inside the image: 0 <= u < width, 0 <= v < height.
    """
    if not isinstance(action, Action):
        return Refusal(NOT_AN_ACTION, f"act() returned a {type(action).__name__}, "
                                      "not a harness.types.Action")
    arms = action.arms()
    if not arms:
        return Refusal(NO_ARM, "the action moves no arm")
    if len(arms) > max_arms:
        return Refusal(SECOND_ARM, f"the action moves {len(arms)} arms "
                                   f"({', '.join(arms)}); this task allows {max_arms}")
    for arm, pick_place in arms.items():
        for name in ("pick", "place"):
            pixel = _pixel(getattr(pick_place, name, None))
            if pixel is None:
                return Refusal(NOT_AN_ACTION, f"{arm} {name} is not a (u, v) pair of numbers")
            if not all(math.isfinite(c) for c in pixel):
                return Refusal(NON_FINITE, f"{arm} {name} {pixel} is not finite")
            u, v = pixel
            if not (0.0 <= u < camera.width and 0.0 <= v < camera.height):
                return Refusal(OFF_IMAGE, f"{arm} {name} {pixel} is outside the "
                                          f"{camera.width}x{camera.height} image")
    return None
