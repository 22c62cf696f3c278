"""The registered method `foldsformer` (Mo et al.'s goal-conditioned space-time model).

Declared on the shared skeleton (baselines/common/learned.py); the torch side is
learner.py. What the `harness.methods` entry point names, so it stays light.
"""

from __future__ import annotations

from typing import ClassVar

from baselines.common.learned import LearnedMethod
from baselines.foldsformer.config import PRESETS, FoldsformerConfig

# why the two splits do not apply (docs/foldsformer.md, "Splits")
GOAL_CONDITIONED = ("Foldsformer is goal-image conditioned and reads no instruction, and "
                    "the paper (BiFold's Table I) evaluates it on seen instructions only")
NOT_APPLICABLE = {
    "usi": f"{GOAL_CONDITIONED}: unseen instructions change nothing it sees",
    "ut": f"{GOAL_CONDITIONED}: an unseen task's subgoal frames would give its goal away",
}


class FoldsformerMethod(LearnedMethod, config=FoldsformerConfig, presets=PRESETS,
                        learner="baselines.foldsformer.learner"):
    description = ("Foldsformer: current depth + the episode's subgoal frames, space-time "
                   "attention, pick and place heatmaps (goal-conditioned; si only)")
    # no context keyframes (the skeleton's default): the subgoals are its context
    subgoal_frames: ClassVar[bool] = True  # the oracle reference's depth after each step
    not_applicable_splits: ClassVar[dict[str, str]] = NOT_APPLICABLE
