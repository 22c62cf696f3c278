"""The registered method `deng`: Deng et al.'s graph model on the shared skeleton
(baselines/common/learned.py), its torch side in learner.py. The `harness.methods` entry
point names this module, so it imports no torch.
"""

from __future__ import annotations

from typing import ClassVar

from baselines.common.learned import LearnedMethod
from baselines.deng.config import PRESETS, DengConfig


class DengMethod(LearnedMethod, config=DengConfig, presets=PRESETS,
                 learner="baselines.deng.learner"):
    description = ("Deng et al.: text + depth patches + a cloth point graph (edge GNN), "
                   "fusion transformer, pick over points, place heatmap")
    preset_notes: ClassVar[dict[str, str]] = {"small": "CPU, graph from scratch"}
