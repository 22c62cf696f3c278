"""Training and loading Foldsformer on the shared foundation (baselines/common): the
dataset, Gaussian targets, the seeded resumable trainer and the checkpoint format.

Loss: the paper's, BCE of the pick heatmap plus BCE of the place heatmap against the
shared Gaussian targets (sigma 5 px) of the acting (right) arm's labels.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from baselines.common.checkpoint import load_checkpoint, read_checkpoint
from baselines.common.data import split_views
from baselines.common.heatmaps import gaussian_targets
from baselines.common.policy import POLICY_DIR
from baselines.common.trainer import seed_everything, train_method
from baselines.foldsformer.config import FoldsformerConfig
from baselines.foldsformer.data import FoldsformerSamples
from baselines.foldsformer.model import FoldsformerModel
from baselines.foldsformer.policy import FoldsformerPolicy

RIGHT = 1  # the acting arm's row in the dataset's per-arm labels ("left", "right")


def build_model(config: FoldsformerConfig, seed: int) -> FoldsformerModel:
    """The network with its initial weights drawn from `seed`."""
    seed_everything(seed)
    return FoldsformerModel(config)


def forward_batch(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
    """(B, 2, H, W) logits of a FoldsformerSamples batch."""
    return model(batch["frames"], batch["frames_valid"])


def loss_function(config: FoldsformerConfig):
    """BCE(pick) + BCE(place), each the mean over pixels and samples."""

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        logits = forward_batch(model, batch)
        h, w = logits.shape[-2:]
        targets = [gaussian_targets(batch[key][:, RIGHT].cpu(), h, w, config.sigma_px)
                   for key in ("pick_px", "place_px")]
        target = torch.stack(targets, 1).to(logits.device, logits.dtype)
        return (F.binary_cross_entropy_with_logits(logits[:, 0], target[:, 0])
                + F.binary_cross_entropy_with_logits(logits[:, 1], target[:, 1]))

    return loss_fn


def datasets(dataset: Any, config: FoldsformerConfig, seed: int
             ) -> tuple[FoldsformerSamples, FoldsformerSamples]:
    """(train, validation) splits, by episode, with the shared augmentation on train."""
    return split_views(dataset, lambda base: FoldsformerSamples(base, config),
                       augment=config.augment, val_fraction=config.val_fraction, seed=seed,
                       with_subgoals=True)


def train_policy(dataset: Any, config: FoldsformerConfig, out_dir: Path, seed: int,
                 device: str) -> FoldsformerPolicy:
    """Train with the shared trainer; a killed training resumes from its last epoch."""
    model = build_model(config, seed)
    digest, epochs = train_method(model, loss_function(config), datasets(dataset, config, seed),
                                  dataset, config.trainer_config(seed, device), asdict(config),
                                  out_dir)
    return FoldsformerPolicy(model.cpu(), asdict(config), digest, epochs)


def build_policy(config: FoldsformerConfig, seed: int) -> FoldsformerPolicy:
    """An untrained policy (random weights): for smoke tests and benchmarks."""
    return FoldsformerPolicy(build_model(config, seed), asdict(config))


def load_policy(directory: Path) -> FoldsformerPolicy:
    """Rebuild a policy saved by `FoldsformerPolicy.save` (a run's `checkpoint/`)."""
    info = read_checkpoint(directory / POLICY_DIR)
    model = build_model(FoldsformerConfig(**info.config), 0)
    load_checkpoint(directory / POLICY_DIR, model)
    return FoldsformerPolicy(model, info.config, info.data_digest, info.epoch)
