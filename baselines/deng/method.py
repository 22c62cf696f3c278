"""The registered method `deng` (Deng et al.'s graph model), declared on the shared
skeleton (baselines/common/learned.py); the torch side is learner.py.

What the `harness.methods` entry point names, so it stays light.
"""

from __future__ import annotations

from typing import Any, ClassVar

from baselines.common.learned import LearnedMethod
from baselines.deng.config import PRESETS, DengConfig


class DengMethod(LearnedMethod):
    description = ("Deng et al.: text + depth patches + a cloth point graph (edge GNN), "
                   "fusion transformer, pick over points, place heatmap")
    context_frames: ClassVar[int] = 0  # the current frame and the instruction only
    config_class = DengConfig
    presets: ClassVar[dict[str, Any]] = PRESETS
    learner = "baselines.deng.learner"
