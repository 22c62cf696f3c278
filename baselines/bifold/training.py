"""Training and loading BiFold on the shared foundation (baselines/common): the dataset,
Gaussian targets, the seeded resumable trainer and the checkpoint format.

The checkpoint config is the BiFoldConfig plus `context_frames`, which is all `load_policy`
needs to rebuild the network before the weights go in.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
from torch import nn

from baselines.bifold.config import BiFoldConfig
from baselines.bifold.model import BiFoldModel
from baselines.bifold.policy import BiFoldPolicy
from baselines.common.checkpoint import load_checkpoint, read_checkpoint
from baselines.common.data import DemoTorchDataset
from baselines.common.heatmaps import gaussian_targets
from baselines.common.policy import POLICY_DIR
from baselines.common.trainer import seed_everything, train_method

RIGHT = 1  # the acting arm's row in the dataset's per-arm labels ("left", "right")


def build_model(config: BiFoldConfig, context_frames: int, seed: int) -> BiFoldModel:
    """The network with its initial weights drawn from `seed`."""
    seed_everything(seed)
    return BiFoldModel(config, context_frames)


def model_config(config: BiFoldConfig, context_frames: int) -> dict[str, Any]:
    return {**asdict(config), "context_frames": context_frames}


def forward_batch(model: BiFoldModel, batch: dict[str, Any]) -> torch.Tensor:
    """(B, 2, H, W) logits of a DemoTorchDataset batch."""
    return model(batch["rgb"], batch["instruction"], batch.get("context_rgb"),
                 batch.get("context_valid"))


def loss_function(config: BiFoldConfig):
    """BCE between the sigmoid heatmaps and the shared Gaussian targets (sigma 5 px)."""
    bce = nn.BCEWithLogitsLoss()

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        logits = forward_batch(model, batch)  # type: ignore[arg-type]
        h, w = logits.shape[-2:]
        pick = gaussian_targets(batch["pick_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        place = gaussian_targets(batch["place_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        target = torch.stack([pick, place], 1).to(logits.device, logits.dtype)
        return bce(logits, target)

    return loss_fn


def datasets(dataset: Any, config: BiFoldConfig, context_frames: int,
             seed: int) -> tuple[DemoTorchDataset, DemoTorchDataset]:
    """(train, validation) splits, by episode, with the shared augmentation on train."""
    common = dict(context_frames=context_frames, seed=seed, val_fraction=config.val_fraction)
    return (DemoTorchDataset(dataset, augment=config.augment, split="train", **common),
            DemoTorchDataset(dataset, augment=False, split="val", **common))


def train_policy(dataset: Any, config: BiFoldConfig, context_frames: int, out_dir: Path,
                 seed: int, device: str) -> BiFoldPolicy:
    """Train with the shared trainer; a killed training resumes from its last epoch."""
    model = build_model(config, context_frames, seed)
    digest, epochs = train_method(model, loss_function(config),
                                  datasets(dataset, config, context_frames, seed), dataset,
                                  config.trainer_config(seed, device),
                                  model_config(config, context_frames), out_dir)
    return BiFoldPolicy(model.cpu(), model_config(config, context_frames), digest, epochs)


def build_policy(config: BiFoldConfig, context_frames: int, seed: int) -> BiFoldPolicy:
    """An untrained policy (random heads): for smoke tests and benchmarks."""
    return BiFoldPolicy(build_model(config, context_frames, seed),
                        model_config(config, context_frames))


def load_policy(directory: Path) -> BiFoldPolicy:
    """Rebuild a policy saved by `BiFoldPolicy.save` (run's `checkpoint/` directory)."""
    info = read_checkpoint(directory / POLICY_DIR)
    stored = dict(info.config)
    context_frames = int(stored.pop("context_frames"))
    model = build_model(BiFoldConfig(**stored), context_frames, 0)
    load_checkpoint(directory / POLICY_DIR, model)
    model.text.clear_cache()
    return BiFoldPolicy(model, info.config, info.data_digest, info.epoch)
