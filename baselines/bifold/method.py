"""The registered BiFold methods: `bifold` (H = 3 context keyframes) and
`bifold_no_context` (the current frame only), declared on the shared skeleton
(baselines/common/learned.py); the torch side is learner.py.

This module is what the `harness.methods` entry points name, so it stays light.
"""

from __future__ import annotations

from typing import ClassVar

from baselines.bifold.config import PRESETS, BiFoldConfig
from baselines.common.learned import LearnedMethod


class BiFoldMethod(LearnedMethod, config=BiFoldConfig, presets=PRESETS,
                   learner="baselines.bifold.learner"):
    description = "BiFold: SigLIP tokens + context keyframes, fusion transformer, heatmaps"
    context_frames: ClassVar[int] = 3
    checkpoint_context = True  # both methods share BiFoldConfig
    preset_notes: ClassVar[dict[str, str]] = {"small": "CPU, vision from scratch"}


class BiFoldNoContextMethod(BiFoldMethod):
    description = "BiFold without context: the current frame and the instruction only"
    context_frames: ClassVar[int] = 0
