"""`cliport`, Shridhar et al.'s CLIPort, registered through the `harness.methods` entry
point, which is why this declaration stays free of torch: the network, loss and acting are
baselines/cliport/learner.py, the rest the shared skeleton (baselines/common/learned.py).
"""

from __future__ import annotations

from typing import ClassVar

from baselines.cliport.config import PRESETS, CLIPortConfig
from baselines.common.learned import LearnedMethod


class CLIPortMethod(LearnedMethod, config=CLIPortConfig, presets=PRESETS,
                    learner="baselines.cliport.learner"):
    description = ("CLIPort: CLIP semantic + RGB-D spatial streams with lateral fusion, "
                   "pick attention, place transport over rotated crops")
    preset_notes: ClassVar[dict[str, str]] = {"small": "CPU, vision from scratch"}
