"""The registered method `foldsformer` (Mo et al.'s goal-conditioned space-time model).

What the `harness.methods` entry point names, so it stays light: torch is imported only
inside build / train / load (`harness list` must not pay for it; baselines/bifold/method.py
is the same pattern).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from baselines.foldsformer.config import PRESETS, FoldsformerConfig
from harness.methods.base import Method, Policy

# why the two splits do not apply (docs/foldsformer.md, "Splits")
GOAL_CONDITIONED = ("Foldsformer is goal-image conditioned and reads no instruction, and "
                    "the paper (BiFold's Table I) evaluates it on seen instructions only")
NOT_APPLICABLE = {
    "usi": f"{GOAL_CONDITIONED}: unseen instructions change nothing it sees",
    "ut": f"{GOAL_CONDITIONED}: an unseen task's subgoal frames would give its goal away",
}


class FoldsformerMethod(Method):
    description = ("Foldsformer: current depth + the episode's subgoal frames, space-time "
                   "attention, pick and place heatmaps (goal-conditioned; si only)")
    needs_training = True
    batched = True
    context_frames: ClassVar[int] = 0  # the subgoals are its context
    subgoal_frames: ClassVar[bool] = True  # the oracle reference's depth after each step
    not_applicable_splits: ClassVar[dict[str, str]] = NOT_APPLICABLE
    config_class = FoldsformerConfig
    presets: ClassVar[dict[str, Any]] = PRESETS
    default_preset = "small"

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        from baselines.foldsformer.training import build_policy

        return build_policy(FoldsformerConfig(**config), seed)

    def train(self, dataset: Any, config: dict[str, Any], out_dir: Path, seed: int,
              device: str = "cpu") -> Policy:
        from baselines.foldsformer.training import train_policy

        return train_policy(dataset, FoldsformerConfig(**config), Path(out_dir), seed,
                            device)

    def load(self, directory: str | Path, seed: int = 0) -> Policy:
        from baselines.foldsformer.training import load_policy

        return load_policy(Path(directory))
