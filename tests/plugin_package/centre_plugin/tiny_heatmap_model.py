"""The torch side of the tiny heatmap method: model, loss, training, the policy."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from baselines.common.checkpoint import load_checkpoint, read_checkpoint, save_checkpoint
from baselines.common.data import DemoTorchDataset
from baselines.common.heatmaps import argmax_pixels, gaussian_targets
from baselines.common.options import TrainingOptions
from baselines.common.trainer import TrainingRun, seed_everything, train
from centre_plugin.tiny_heatmap import TinyHeatmapConfig
from harness.methods.base import Policy
from harness.types import Action, Observation
from harness.util.jsonvalues import parameters_digest

RIGHT = 1  # the acting arm's row in the dataset's per-arm labels ("left", "right")


def build_model(config: TinyHeatmapConfig, seed: int) -> nn.Module:
    seed_everything(seed)
    w = config.width
    return nn.Sequential(
        nn.Conv2d(5, w, 5, stride=4, padding=2), nn.ReLU(),
        nn.Conv2d(w, w, 3, padding=1), nn.ReLU(),
        nn.Conv2d(w, 2, 1), nn.Upsample(scale_factor=4, mode="bilinear"))


def _inputs(rgb: torch.Tensor, depth: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(B, 5, H, W): RGB in [0, 1], depth, mask."""
    return torch.cat([rgb.float() / 255.0, depth[:, None].float(), mask[:, None].float()], 1)


def _loss(config: TinyHeatmapConfig):
    bce = nn.BCEWithLogitsLoss()

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        logits = model(_inputs(batch["rgb"], batch["depth"], batch["mask"]))
        h, w = logits.shape[-2:]
        pick = gaussian_targets(batch["pick_px"][:, RIGHT], h, w, config.sigma_px)
        place = gaussian_targets(batch["place_px"][:, RIGHT], h, w, config.sigma_px)
        target = torch.stack([pick, place], 1).to(logits.dtype)
        return bce(logits, target)

    return loss_fn


def train_policy(dataset: Any, config: TinyHeatmapConfig, out_dir: Path, seed: int,
                 device: str) -> HeatmapPolicy:
    """Train with the shared trainer; a killed training resumes from its last epoch."""
    model = build_model(config, seed)
    common = dict(context_frames=0, seed=seed, val_fraction=config.val_fraction)
    train_ds = DemoTorchDataset(dataset, augment=config.augment, split="train", **common)
    val_ds = DemoTorchDataset(dataset, augment=False, split="val", **common)
    options = TrainingOptions(epochs=config.epochs, batch_size=config.batch_size,
                              lr=config.lr)
    run = TrainingRun(seed=seed, device=device, progress=False, log_every=1000)
    result = train(model, _loss(config), train_ds, val_ds if len(val_ds) else None, options,
                   out_dir, data_digest=parameters_digest(dataset.parameters), run=run,
                   model_config=asdict(config), resume=True)
    load_checkpoint(result.checkpoint, model)
    return HeatmapPolicy(model, asdict(config), parameters_digest(dataset.parameters),
                         result.epochs_completed)


def load_policy(directory: Path) -> HeatmapPolicy:
    info = read_checkpoint(directory / "policy")
    config = TinyHeatmapConfig(**info.config)
    model = build_model(config, 0)
    load_checkpoint(directory / "policy", model)
    return HeatmapPolicy(model, info.config, info.data_digest, info.epoch)


class HeatmapPolicy(Policy):
    """Pick at the pick heatmap's argmax snapped to the cloth, place at the place argmax."""

    def __init__(self, model: nn.Module, config: dict[str, Any], data_digest: str = "",
                 epoch: int = 0) -> None:
        self.model = model.eval().cpu()
        self.config = config
        self.data_digest = data_digest
        self.epoch = epoch
        self.batches: list[int] = []
        self.heatmaps: dict[str, np.ndarray] | None = None  # of the last observation

    def act(self, observation: Observation) -> Action:
        return self.act_batch([observation])[0]

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        # One forward pass per observation, stacked: a convolution's floating-point sums
        # may differ with the batch size, and results must not depend on the batching.
        self.batches.append(len(observations))
        with torch.no_grad():
            logits = torch.cat([self.model(_inputs(
                torch.from_numpy(np.ascontiguousarray(o.rgb.transpose(2, 0, 1)))[None],
                torch.from_numpy(o.depth)[None], torch.from_numpy(o.mask)[None]))
                for o in observations])
        masks = torch.from_numpy(np.stack([o.mask for o in observations]))
        picks = argmax_pixels(logits[:, 0], masks)
        places = argmax_pixels(logits[:, 1])
        last = torch.sigmoid(logits[-1]).numpy()
        self.heatmaps = {"pick": last[0], "place": last[1]}
        return [Action.single(tuple(map(float, p)), tuple(map(float, q)))
                for p, q in zip(picks, places, strict=True)]

    def last_heatmaps(self) -> dict[str, np.ndarray] | None:
        """The Policy hook for `harness render --heatmaps`: the last action's maps."""
        return self.heatmaps

    def save(self, directory: str | Path) -> None:
        save_checkpoint(Path(directory) / "policy", self.config, self.model, epoch=self.epoch,
                        data_digest=self.data_digest)

    def describe(self) -> dict[str, Any]:
        return {"policy": "tiny_heatmap", "config": self.config}
