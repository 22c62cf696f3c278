"""Training and loading Deng et al.'s model on the shared foundation (baselines/common):
the dataset, Gaussian targets, the seeded resumable trainer and the checkpoint format.

Loss: the pick's loss over each sample's valid points (the label is the point nearest the
demonstrated pick; Deng's BCE against its one-hot by default, or a cross-entropy) plus the
place heatmap's loss against the shared Gaussian target (sigma 5 px; Deng's per-pixel BCE by
default, or a cross-entropy over the pixels), per acting arm.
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
from baselines.common.heatmaps import gaussian_targets, heatmap_cross_entropy
from baselines.common.policy import POLICY_DIR
from baselines.common.trainer import seed_everything, train_method
from baselines.deng.config import DengConfig
from baselines.deng.data import DengSamples
from baselines.deng.model import DengModel
from baselines.deng.policy import DengPolicy

RIGHT = 1  # the right arm's row in the dataset's per-arm labels ("left", "right")


def head_arms(config: DengConfig) -> list[int]:
    """The dataset arm row each head predicts: the right arm alone, or both."""
    return [RIGHT] if config.arms == 1 else [0, 1]


def build_model(config: DengConfig, seed: int, load_pretrained: bool = True) -> DengModel:
    """The network with its initial weights drawn from `seed`."""
    seed_everything(seed)
    return DengModel(config, load_pretrained=load_pretrained)


def forward_batch(model: nn.Module, batch: dict[str, Any]) -> tuple[torch.Tensor, torch.Tensor]:
    """The model on a training batch; a pick-conditioned place sees the labelled pick
    (teacher forcing), so that it learns where to place from the right corner."""
    labels = batch["pick_node"][:, head_arms(model.config)]
    return model(batch["depth_input"], batch["points"], batch["points_valid"],
                 batch["instruction"], pick_nodes=labels)


def pick_loss(logits: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor,
              kind: str) -> torch.Tensor:
    """(B,) pick loss of (B, N) point logits against (B,) labelled point indices.

    "bce" is Deng et al.'s (their train.py): a sigmoid per point against the one-hot of the
    labelled point, averaged over the sample's valid points, so that it is on the scale of
    the place heatmap's BCE (both are a mean of per-element BCEs with one small positive
    region). "cross_entropy" is a softmax over the points; padded points carry -1e4
    logits, so they take no probability mass.
    """
    logits = logits.float()
    if kind == "cross_entropy":
        return F.cross_entropy(logits, labels, reduction="none")
    one_hot = F.one_hot(labels, logits.shape[-1]).to(logits.dtype)
    per_point = F.binary_cross_entropy_with_logits(logits, one_hot, reduction="none")
    weights = valid.to(logits.dtype)
    return (per_point * weights).sum(-1) / weights.sum(-1).clamp(min=1)


def place_loss(logits: torch.Tensor, targets: torch.Tensor, kind: str) -> torch.Tensor:
    """(B,) place loss of (B, H, W) heatmap logits against (B, H, W) Gaussian targets:
    "bce" is Deng et al.'s per-pixel BCE averaged over the map, "cross_entropy" a softmax
    over the pixels (baselines/common/heatmaps.py `heatmap_cross_entropy`)."""
    if kind == "cross_entropy":
        return heatmap_cross_entropy(logits, targets)
    return F.binary_cross_entropy_with_logits(logits, targets, reduction="none").mean((-2, -1))


def loss_function(config: DengConfig):
    """pick_weight * pick loss over points + place loss of the heatmap, summed over the
    heads and averaged over each head's acting samples (the right arm's only, with one
    arm)."""

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        pick, place = forward_batch(model, batch)
        h, w = place.shape[-2:]
        valid = batch["points_valid"].to(pick.device, torch.bool)
        total = place.new_zeros(())
        for head, arm in enumerate(head_arms(config)):
            active = batch["arm_active"][:, arm].to(torch.bool) if config.arms > 1 else None
            labels = batch["pick_node"][:, arm].to(pick.device)
            target = gaussian_targets(batch["place_px"][:, arm].cpu(), h, w, config.sigma_px)
            target = target.to(place.device, place.dtype)
            picked = pick_loss(pick[:, head], labels, valid, config.pick_loss)
            placed = place_loss(place[:, head], target, config.place_loss)
            per_sample = config.pick_weight * picked + placed
            if active is None:
                total = total + per_sample.mean()
            else:
                total = total + (per_sample * active).sum() / active.sum().clamp(min=1)
        return total

    return loss_fn


def datasets(dataset: Any, config: DengConfig, seed: int) -> tuple[DengSamples, DengSamples]:
    """(train, validation) splits, by episode, with the shared augmentation on train."""
    return split_views(dataset, lambda base: DengSamples(base, config), augment=config.augment,
                       val_fraction=config.val_fraction, seed=seed)


def train_policy(dataset: Any, config: DengConfig, out_dir: Path, seed: int,
                 device: str) -> DengPolicy:
    """Train with the shared trainer; a killed training resumes from its last epoch."""
    model = build_model(config, seed)
    digest, epochs = train_method(model, loss_function(config), datasets(dataset, config, seed),
                                  dataset, config.trainer_config(seed, device), asdict(config),
                                  out_dir)
    model.text.clear_cache()
    return DengPolicy(model.cpu(), asdict(config), digest, epochs)


def build_policy(config: DengConfig, seed: int) -> DengPolicy:
    """An untrained policy (random heads): for smoke tests and benchmarks."""
    return DengPolicy(build_model(config, seed), asdict(config))


def load_policy(directory: Path) -> DengPolicy:
    """Rebuild a policy saved by `DengPolicy.save` (a run's `checkpoint/` directory); a
    pretrained graph encoder comes from the checkpoint, not from its original file."""
    info = read_checkpoint(directory / POLICY_DIR)
    model = build_model(DengConfig(**info.config), 0, load_pretrained=False)
    load_checkpoint(directory / POLICY_DIR, model)
    model.text.clear_cache()
    return DengPolicy(model, info.config, info.data_digest, info.epoch)
