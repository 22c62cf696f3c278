"""CLIPort's loss: the attention's cross-entropy over the pixels, with the demonstrated
pick's pixel as the one-hot label, plus the transport's cross-entropy over pixels x
rotations, with the demonstrated place's pixel in the unrotated bin (the harness's
actions carry no gripper yaw); the transport crops around the demonstrated pick, as
CLIPort trains it. Each is summed over its classes (`loss_reduction: "sum"`) or, as the
official `cross_entropy_with_logits` does, averaged over them ("mean": the sum divided by
the number of classes; CLIPort found both to work equally well), then averaged over the
batch. `labels` "gaussian" (the `small` recipe) spreads each label as the shared Gaussian
target (baselines/common/heatmaps.py `heatmap_cross_entropy`); the place's lies in the
unrotated bin, every other rotation's map is 0.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from baselines.cliport.config import CLIPortConfig
from baselines.common.heatmaps import gaussian_targets, heatmap_cross_entropy
from baselines.common.readout import RIGHT
from baselines.common.trainer import LossFn


def pixel_index(points_uv: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """(B, 2) (u, v) points -> (B,) row-major indices of the pixels holding them."""
    cols = points_uv[:, 0].floor().long().clamp(0, width - 1)
    rows = points_uv[:, 1].floor().long().clamp(0, height - 1)
    return rows * width + cols


def forward_batch(model: nn.Module, batch: dict[str, Any]
                  ) -> tuple[torch.Tensor, torch.Tensor]:
    """(pick (B, H, W), place (B, A, H, W)) logits, the transport around the labels' picks."""
    return model(batch["rgb"], batch["height"], batch["instruction"],
                 batch["pick_px"][:, RIGHT])


def loss_function(config: CLIPortConfig) -> LossFn:
    """Pick cross-entropy plus place cross-entropy on one-hot labels (module docstring)."""

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        pick, place = forward_batch(model, batch)
        h, w = pick.shape[-2:]
        if config.labels == "gaussian":
            return _gaussian_loss(pick, place, batch, config)
        pick_label = pixel_index(batch["pick_px"][:, RIGHT], h, w).to(pick.device)
        # the unrotated bin comes first, so its pixel's index over (A, H, W) is the same
        place_label = pixel_index(batch["place_px"][:, RIGHT], h, w).to(place.device)
        pick_ce = F.cross_entropy(pick.flatten(1).float(), pick_label)
        place_ce = F.cross_entropy(place.flatten(1).float(), place_label)
        if config.loss_reduction == "mean":
            return pick_ce / pick[0].numel() + place_ce / place[0].numel()
        return pick_ce + place_ce

    return loss_fn


def _gaussian_loss(pick: torch.Tensor, place: torch.Tensor, batch: dict[str, Any],
                   config: CLIPortConfig) -> torch.Tensor:
    """The recipe's cross-entropies: pick over (H, W), place over (rotations x H, W), each
    against the Gaussian of its label (the place's in the unrotated bin, rows 0..H-1)."""
    b, a, h, w = place.shape
    pick_t = gaussian_targets(batch["pick_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
    place_t = torch.zeros(b, a * h, w)
    place_t[:, :h] = gaussian_targets(batch["place_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
    pick_ce = heatmap_cross_entropy(pick, pick_t.to(pick.device))
    place_ce = heatmap_cross_entropy(place.reshape(b, a * h, w), place_t.to(place.device))
    if config.loss_reduction == "mean":
        return (pick_ce / pick[0].numel()).mean() + (place_ce / place[0].numel()).mean()
    return pick_ce.mean() + place_ce.mean()
