"""Two arms for the learned methods: which arm's maps a one-arm step trains, and which arms
act when a two-arm model reads its maps out (docs/bimanual.md, "The learned methods on the
bimanual tasks").

Rows follow the dataset's per-arm labels, ARMS = ("left", "right") (baselines/common/
data.py). A two-arm model has a pick and a place head per arm; a one-arm step of the
bimanual tasks moves one arm and leaves the other idle. Two treatments of the idle arm
(`idle_maps`, an option of BiFold's and Deng's configs):

* "zeros", the BiFold official code's (bifold/data/processor.py `Processor.__call__`
  builds an idle arm's targets with `_make_gaussmap()` of no point: all zeros, and
  bifold/losses/__init__.py `BCEGaussMap._bimanual_loss` sums the BCE of all four maps):
  the idle arm's maps are trained towards zero everywhere. Acting (bifold/models/
  __init__.py `BaseModel.get_action`): an arm acts when its pick map's value at its
  chosen pick, its confidence, is at least `threshold` (0.01 there), and the more
  confident arm always acts, so that every step moves at least one arm.
* "ignored": an idle arm's maps get no loss at all (its labels are not read either), so
  its maps say nothing about whether it should act. The arm then comes from the
  instruction: the annotation appends "only using the {left/right} arm" to every one-arm
  step's instruction (tasks/bimanual/annotate.py `with_one_arm`, the paper's rule), and
  an instruction without that suffix moves both arms.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import torch

from baselines.common.readout import LEFT, RIGHT
from harness.types import Action, PixelPickPlace

IDLE_MAPS = ("zeros", "ignored")
OFFICIAL_THRESHOLD = 0.01  # bifold/models/__init__.py `BaseModel.threshold`
_ONE_ARM = re.compile(r"only using the (left|right) arm\W*$", re.IGNORECASE)


def instruction_arms(instruction: str) -> tuple[bool, bool]:
    """(left acts, right acts) as the instruction says: its one-arm suffix names the only
    arm; without one both act."""
    match = _ONE_ARM.search(instruction.strip())
    if match is None:
        return True, True
    left = match.group(1).lower() == "left"
    return left, not left


def confident_arms(confidence: torch.Tensor, threshold: float) -> torch.Tensor:
    """(B, 2) bool acting arms from (B, 2) pick confidences (probabilities): the official
    rule, each arm at or above `threshold`, and the most confident arm in any case (ties
    to the left, as numpy's argmax there)."""
    acting = confidence >= threshold
    best = torch.argmax(confidence, 1)
    acting[torch.arange(len(confidence)), best] = True
    return acting


def two_arm_actions(picks: torch.Tensor | np.ndarray, places: torch.Tensor | np.ndarray,
                    acting: torch.Tensor | np.ndarray) -> list[Action]:
    """One action per row from (B, 2, 2) picks and places per arm (u, v) and (B, 2) bool
    acting arms; an arm that does not act is None."""
    picks, places = np.asarray(picks, float), np.asarray(places, float)
    acting = np.asarray(acting, bool)
    actions = []
    for pick, place, on in zip(picks, places, acting, strict=True):
        arms = [PixelPickPlace(tuple(map(float, pick[a])), tuple(map(float, place[a])))
                if on[a] else None for a in (LEFT, RIGHT)]
        actions.append(Action(left=arms[LEFT], right=arms[RIGHT]))
    return actions


def acting_rows(idle_maps: str, confidence: torch.Tensor, threshold: float,
                instructions: Sequence[str]) -> torch.Tensor:
    """(B, 2) bool: the arms that act, by the config's treatment of idle arms (module
    docstring)."""
    if idle_maps == "zeros":
        return confident_arms(confidence, threshold)
    return torch.tensor([instruction_arms(text) for text in instructions], dtype=torch.bool)


def picture_arm(acting: torch.Tensor) -> int:
    """The arm whose maps the picture hook shows for one observation's (2,) acting arms:
    the right one unless only the left acts (the hook draws one pick and one place)."""
    return LEFT if bool(acting[LEFT]) and not bool(acting[RIGHT]) else RIGHT
