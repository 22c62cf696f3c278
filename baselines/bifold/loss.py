"""BiFold's loss: BCE between the sigmoid heatmaps and the shared Gaussian targets (sigma
5 px, baselines/common/heatmaps.py) of the acting (right) arm's pick and place, or, with
`heatmap_loss` "cross_entropy" (the `small` recipe), each map's cross-entropy over its
pixels against the same targets.

Two options (baselines/bifold/config.py) give the official code's form (bifold/losses/
__init__.py `BCEGaussMap._single_loss`): `loss_maps` "sum" adds the pick map's mean BCE
to the place map's (ours: one mean over both, half the scale), and `loss_input`
"sigmoid" computes torch's BCELoss on the sigmoid maps as theirs does, which clamps each
log at -100: where the sigmoid saturates in float32 that pixel's loss stops at 100 and its
gradient at 0, where BCE with logits keeps both exact.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from baselines.bifold.config import BiFoldConfig
from baselines.common.heatmaps import gaussian_targets, pick_place_cross_entropy
from baselines.common.readout import RIGHT
from baselines.common.trainer import LossFn


def forward_batch(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
    """(B, 2, H, W) logits of a DemoTorchDataset batch."""
    return model(batch["rgb"], batch["instruction"], batch.get("context_rgb"),
                 batch.get("context_valid"))


def map_losses(logits: torch.Tensor, target: torch.Tensor, config: BiFoldConfig
               ) -> torch.Tensor:
    """The loss of (B, 2, H, W) logits against targets of the same shape."""
    if config.heatmap_loss == "cross_entropy":
        return pick_place_cross_entropy(logits, target)
    if config.loss_input == "logits" and config.loss_maps == "mean":
        return F.binary_cross_entropy_with_logits(logits, target)
    if config.loss_input == "sigmoid":
        # BCELoss refuses autocast's half precision: the official code trains in fp32
        with torch.autocast(logits.device.type, enabled=False):
            probs, target = torch.sigmoid(logits.float()), target.float()
            per_map = [F.binary_cross_entropy(probs[:, i], target[:, i]) for i in range(2)]
    else:
        per_map = [F.binary_cross_entropy_with_logits(logits[:, i], target[:, i])
                   for i in range(2)]
    total = per_map[0] + per_map[1]
    return total if config.loss_maps == "sum" else total / 2


def loss_function(config: BiFoldConfig) -> LossFn:
    """The (pick, place) logits' loss against the Gaussian targets (`map_losses`)."""

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        logits = forward_batch(model, batch)
        h, w = logits.shape[-2:]
        pick = gaussian_targets(batch["pick_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        place = gaussian_targets(batch["place_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        target = torch.stack([pick, place], 1).to(logits.device, logits.dtype)
        return map_losses(logits, target, config)

    return loss_fn
