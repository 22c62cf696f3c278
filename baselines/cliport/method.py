"""The registered method `cliport` (Shridhar et al.'s CLIPort), declared on the shared
skeleton (baselines/common/learned.py); the torch side is learner.py.

What the `harness.methods` entry point names, so it stays light.
"""

from __future__ import annotations

from typing import Any, ClassVar

from baselines.cliport.config import PRESETS, CLIPortConfig
from baselines.common.learned import LearnedMethod


class CLIPortMethod(LearnedMethod):
    description = ("CLIPort: CLIP semantic + RGB-D spatial streams with lateral fusion, "
                   "pick attention, place transport over rotated crops")
    context_frames: ClassVar[int] = 0  # the current frame and the instruction only
    config_class = CLIPortConfig
    presets: ClassVar[dict[str, Any]] = PRESETS
    learner = "baselines.cliport.learner"
