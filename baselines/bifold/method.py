"""The registered BiFold methods: `bifold` (H = 3 context keyframes) and
`bifold_no_context` (the current frame only).

This module is what the `harness.methods` entry points name, so it stays light: torch and
transformers are imported only inside build / train / load (`harness list` must not pay
for them; tests/plugin_package/centre_plugin/tiny_heatmap.py is the pattern).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from baselines.bifold.config import PRESETS, BiFoldConfig
from harness.methods.base import Method, Policy


class BiFoldMethod(Method):
    description = "BiFold: SigLIP tokens + context keyframes, fusion transformer, heatmaps"
    needs_training = True
    batched = True
    context_frames: ClassVar[int] = 3
    config_class = BiFoldConfig
    presets: ClassVar[dict[str, Any]] = PRESETS
    default_preset = "small"

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        from baselines.bifold.training import build_policy

        return build_policy(BiFoldConfig(**config), self.context_frames, seed)

    def train(self, dataset: Any, config: dict[str, Any], out_dir: Path, seed: int,
              device: str = "cpu") -> Policy:
        from baselines.bifold.training import train_policy

        return train_policy(dataset, BiFoldConfig(**config), self.context_frames,
                            Path(out_dir), seed, device)

    def load(self, directory: str | Path, seed: int = 0) -> Policy:
        from baselines.bifold.training import load_policy

        return load_policy(Path(directory))


class BiFoldNoContextMethod(BiFoldMethod):
    description = "BiFold without context: the current frame and the instruction only"
    context_frames: ClassVar[int] = 0
