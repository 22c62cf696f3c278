"""A tiny torch heatmap method for the tests (never offered to users): the whole learning
foundation in miniature. It trains through baselines.common's dataset, heatmaps, trainer
and checkpoints, resumes a killed training, loads once and acts batched.

This module is light (no torch at import): `harness list` must not import torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from harness.methods.base import Method, Policy


@dataclass(frozen=True)
class TinyHeatmapConfig:
    width: int = 8  # conv channels
    epochs: int = 2
    batch_size: int = 4
    lr: float = 3e-3
    sigma_px: float = 5.0
    val_fraction: float = 0.2
    augment: bool = True


class TinyHeatmapMethod(Method):
    description = "test plugin: a tiny torch heatmap learner (pick and place heatmaps)"
    needs_training = True
    batched = True
    context_frames = 0
    config_class = TinyHeatmapConfig
    presets: ClassVar[dict[str, Any]] = {"tiny": TinyHeatmapConfig(),
                                         "small": TinyHeatmapConfig(width=16, epochs=10)}
    default_preset = "tiny"

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        from centre_plugin.tiny_heatmap_model import HeatmapPolicy, build_model

        return HeatmapPolicy(build_model(TinyHeatmapConfig(**config), seed), config)

    def train(self, dataset: Any, config: dict[str, Any], out_dir: Path, seed: int,
              device: str = "cpu") -> Policy:
        from centre_plugin.tiny_heatmap_model import train_policy

        return train_policy(dataset, TinyHeatmapConfig(**config), Path(out_dir), seed, device)

    def load(self, directory: str | Path, seed: int = 0) -> Policy:
        from centre_plugin.tiny_heatmap_model import load_policy

        return load_policy(Path(directory))
