"""The registered method `cliport` (Shridhar et al.'s CLIPort).

What the `harness.methods` entry point names, so it stays light: torch and transformers
are imported only inside build / train / load (`harness list` must not pay for them;
baselines/bifold/method.py is the same pattern).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from baselines.cliport.config import PRESETS, CLIPortConfig
from harness.methods.base import Method, Policy


class CLIPortMethod(Method):
    description = ("CLIPort: CLIP semantic + RGB-D spatial streams with lateral fusion, "
                   "pick attention, place transport over rotated crops")
    needs_training = True
    batched = True
    context_frames: ClassVar[int] = 0  # the current frame and the instruction only
    config_class = CLIPortConfig
    presets: ClassVar[dict[str, Any]] = PRESETS
    default_preset = "small"

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        from baselines.cliport.training import build_policy

        return build_policy(CLIPortConfig(**config), seed)

    def train(self, dataset: Any, config: dict[str, Any], out_dir: Path, seed: int,
              device: str = "cpu") -> Policy:
        from baselines.cliport.training import train_policy

        return train_policy(dataset, CLIPortConfig(**config), Path(out_dir), seed, device)

    def load(self, directory: str | Path, seed: int = 0) -> Policy:
        from baselines.cliport.training import load_policy

        return load_policy(Path(directory))
