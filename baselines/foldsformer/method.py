"""The registered method `foldsformer` (Mo et al.'s goal-conditioned space-time model).

Declared on the shared skeleton (baselines/common/learned.py); the torch side is
learner.py. What the `harness.methods` entry point names, so it stays light.
"""

from __future__ import annotations

from typing import Any, ClassVar

from baselines.common.learned import LearnedMethod
from baselines.foldsformer.config import PRESETS, SUBGOAL_SLOTS, FoldsformerConfig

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
    preset_notes: ClassVar[dict[str, str]] = {"small": "CPU, narrower"}
    subgoal_frames: ClassVar[bool] = True  # the oracle reference's depth after each step
    # The previous keyframes reach back to step 0 in every episode (at most SUBGOAL_SLOTS
    # steps): the official subgoal layout's first frame is the episode's first
    # (inputs.start_frame). The network reads no other context; training reads the first
    # frame from the episode itself, so its samples carry none (`datasets`).
    context_frames: ClassVar[int] = SUBGOAL_SLOTS - 1
    not_applicable_splits: ClassVar[dict[str, str]] = NOT_APPLICABLE

    def datasets(self, dataset: Any, config: Any, seed: int) -> tuple[Any, Any]:
        """The shared (train, validation) samples without context windows, which the
        training view never reads (baselines/foldsformer/data.py)."""
        from baselines.common.data import split_views
        from baselines.foldsformer.data import FoldsformerSamples

        return split_views(dataset, lambda base: FoldsformerSamples(base, config),
                           augment=config.augment, val_fraction=config.val_fraction,
                           seed=seed, context_frames=0, with_subgoals=True, with_rgb=False)
