"""Foldsformer's loss, the paper's: BCE of the pick heatmap plus BCE of the place heatmap
against the shared Gaussian targets (sigma 5 px, baselines/common/heatmaps.py) of the
acting (right) arm's labels; `heatmap_loss` "cross_entropy" (the `small` recipe) takes
each map's cross-entropy over its pixels instead. `target_centre="pixel"` (`paper`) puts
each Gaussian's centre on its label's pixel, as the official make_gaussmap rounds the
point to a pixel."""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from baselines.common.heatmaps import gaussian_targets, pick_place_cross_entropy
from baselines.common.readout import RIGHT
from baselines.common.trainer import LossFn
from baselines.foldsformer.config import FoldsformerConfig


def forward_batch(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
    """(B, 2, H, W) logits of a FoldsformerSamples batch."""
    return model(batch["frames"], batch["frames_valid"])


def loss_function(config: FoldsformerConfig) -> LossFn:
    """BCE(pick) + BCE(place), each the mean over pixels and samples, or the recipe's
    cross-entropies (`heatmap_loss`)."""

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        logits = forward_batch(model, batch)
        h, w = logits.shape[-2:]
        targets = [gaussian_targets(_centre(batch[key][:, RIGHT].cpu(), config), h, w,
                                    config.sigma_px)
                   for key in ("pick_px", "place_px")]
        target = torch.stack(targets, 1).to(logits.device, logits.dtype)
        if config.heatmap_loss == "cross_entropy":
            return pick_place_cross_entropy(logits, target)
        return (F.binary_cross_entropy_with_logits(logits[:, 0], target[:, 0])
                + F.binary_cross_entropy_with_logits(logits[:, 1], target[:, 1]))

    return loss_fn


def _centre(points: torch.Tensor, config: FoldsformerConfig) -> torch.Tensor:
    """The Gaussians' centres: the labels, or their pixels' centres (target_centre)."""
    if config.target_centre == "pixel":
        return torch.floor(points) + 0.5
    return points
