"""The registered method `deng` (Deng et al.'s graph model).

What the `harness.methods` entry point names, so it stays light: torch, torch_geometric
and transformers are imported only inside build / train / load (`harness list` must not
pay for them; baselines/bifold/method.py is the same pattern).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from baselines.deng.config import PRESETS, DengConfig
from harness.methods.base import Method, Policy


class DengMethod(Method):
    description = ("Deng et al.: text + depth patches + a cloth point graph (edge GNN), "
                   "fusion transformer, pick over points, place heatmap")
    needs_training = True
    batched = True
    context_frames: ClassVar[int] = 0  # the current frame and the instruction only
    config_class = DengConfig
    presets: ClassVar[dict[str, Any]] = PRESETS
    default_preset = "small"

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        from baselines.deng.training import build_policy

        return build_policy(DengConfig(**config), seed)

    def train(self, dataset: Any, config: dict[str, Any], out_dir: Path, seed: int,
              device: str = "cpu") -> Policy:
        from baselines.deng.training import train_policy

        return train_policy(dataset, DengConfig(**config), Path(out_dir), seed, device)

    def load(self, directory: str | Path, seed: int = 0) -> Policy:
        from baselines.deng.training import load_policy

        return load_policy(Path(directory))
