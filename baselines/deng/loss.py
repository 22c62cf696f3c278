"""Deng et al.'s loss: the pick's loss over each sample's valid points (the label is the
point nearest the demonstrated pick; Deng's BCE against its one-hot by default, or a
cross-entropy) plus the place heatmap's loss against the shared Gaussian target (sigma
5 px; Deng's per-pixel BCE by default, or a cross-entropy over the pixels), for the
acting (right) arm. With two arms (`arms` 2) each arm's heads against its own labels, an
idle arm's labels all zeros under `idle_maps` "zeros" (BiFold's official code), or an
idle arm's heads out of the loss under "ignored" (baselines/common/arms.py)."""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from baselines.common.heatmaps import gaussian_targets, heatmap_cross_entropy
from baselines.common.readout import LEFT, RIGHT
from baselines.common.trainer import LossFn
from baselines.deng.config import DengConfig


def forward_batch(model: nn.Module, batch: dict[str, Any]) -> tuple[torch.Tensor, torch.Tensor]:
    """The model on a training batch; a pick-conditioned place sees the labelled pick
    (teacher forcing), so that it learns where to place from the right corner."""
    labels = batch["pick_node"] if model.config.arms == 2 else batch["pick_node"][:, [RIGHT]]
    return model(batch["depth_input"], batch["points"], batch["points_valid"],
                 batch["instruction"], pick_nodes=labels)


def duplicates(points: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor
               ) -> torch.Tensor:
    """(B, N) float: 1 at every valid point at the labelled point's position. The official
    label (utils/dataset.py: `distances == np.min(distances)`) is 1 at each of them, and
    fewer_points "repeat" repeats a point; without repeats it is the one-hot."""
    rows = torch.arange(points.shape[0], device=points.device)
    same = (points == points[rows, labels][:, None]).all(-1) & valid
    return same.to(points.dtype)


def pick_loss(logits: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor,
              kind: str, target: torch.Tensor | None = None) -> torch.Tensor:
    """(B,) pick loss of (B, N) point logits against (B,) labelled point indices.

    "bce" is Deng et al.'s (their train.py): a sigmoid per point against the one-hot of the
    labelled point, averaged over the sample's valid points, so that it is on the scale of
    the place heatmap's BCE (both are a mean of per-element BCEs with one small positive
    region). "cross_entropy" is a softmax over the points; padded points carry -1e4
    logits, so they take no probability mass. `target` ((B, N)) replaces the BCE's
    one-hot (`duplicates`).
    """
    logits = logits.float()
    if kind == "cross_entropy":
        return F.cross_entropy(logits, labels, reduction="none")
    one_hot = (F.one_hot(labels, logits.shape[-1]).to(logits.dtype) if target is None
               else target.to(logits.device, logits.dtype))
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


def loss_function(config: DengConfig) -> LossFn:
    """pick_weight * pick loss over points + place loss of the heatmap, averaged over the
    samples (the one head is the right arm's, DengConfig.arms)."""

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        if config.arms == 2:
            return two_arm_loss(model, batch, config)
        pick, place = forward_batch(model, batch)
        h, w = place.shape[-2:]
        valid = batch["points_valid"].to(pick.device, torch.bool)
        labels = batch["pick_node"][:, RIGHT].to(pick.device)
        target = gaussian_targets(batch["place_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        target = target.to(place.device, place.dtype)
        official = None  # the official multi-hot label where points repeat
        if config.fewer_points == "repeat":
            official = duplicates(batch["points"].to(pick.device), labels, valid)
        picked = pick_loss(pick[:, 0], labels, valid, config.pick_loss, official)
        placed = place_loss(place[:, 0], target, config.place_loss)
        return place.new_zeros(()) + (config.pick_weight * picked + placed).mean()

    return loss_fn


def two_arm_loss(model: nn.Module, batch: dict[str, Any], config: DengConfig) -> torch.Tensor:
    """Each arm's pick_weight * pick loss + place loss. "zeros": an idle arm's point label
    and place target are all zeros, and the arms' losses add up (the official
    `_bimanual_loss` sums all four), averaged over the samples. "ignored": only the acting
    arms' losses, averaged over the acting (sample, arm) pairs."""
    pick, place = forward_batch(model, batch)
    h, w = place.shape[-2:]
    valid = batch["points_valid"].to(pick.device, torch.bool)
    active = batch["arm_active"].to(pick.device, torch.bool)
    points = batch["points"].to(pick.device)
    per_arm = []
    for arm in (LEFT, RIGHT):
        labels = batch["pick_node"][:, arm].to(pick.device)
        target = gaussian_targets(batch["place_px"][:, arm].cpu(), h, w, config.sigma_px)
        target = target.to(place.device, place.dtype)
        official = None
        if config.fewer_points == "repeat":
            official = duplicates(points, labels, valid)
        if config.idle_maps == "zeros":
            on = active[:, arm]
            if official is None:
                official = F.one_hot(labels, pick.shape[-1]).to(points.dtype)
            official = official * on[:, None].to(official.dtype)
            target = target * on[:, None, None].to(target.dtype)
        picked = pick_loss(pick[:, arm], labels, valid, config.pick_loss, official)
        placed = place_loss(place[:, arm], target, config.place_loss)
        per_arm.append(config.pick_weight * picked + placed)
    losses = torch.stack(per_arm, 1)  # (B, 2)
    if config.idle_maps == "zeros":
        return place.new_zeros(()) + losses.sum(1).mean()
    weights = active.to(losses.dtype)
    return place.new_zeros(()) + (losses * weights).sum() / weights.sum().clamp(min=1)
