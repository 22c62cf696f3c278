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

With `arms` "both" the four maps (left pick, left place, right pick, right place) are
trained against each arm's targets; an idle arm's are zeros under `idle_maps` "zeros"
(the official code's: its maps learn to stay low, the same loss over all four maps), or
its maps get no loss at all under "ignored" (baselines/common/arms.py).
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from baselines.bifold.config import BiFoldConfig
from baselines.common.heatmaps import (
    gaussian_targets,
    heatmap_cross_entropy,
    pick_place_cross_entropy,
)
from baselines.common.readout import LEFT, RIGHT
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


def two_arm_targets(batch: dict[str, Any], h: int, w: int, sigma_px: float) -> torch.Tensor:
    """(B, 4, H, W) targets: left pick, left place, right pick, right place; an idle arm's
    two are zeros (the official `_make_gaussmap()` of no point)."""
    maps = []
    active = batch["arm_active"].cpu().to(torch.bool)
    for arm in (LEFT, RIGHT):
        on = active[:, arm, None, None].float()
        for key in ("pick_px", "place_px"):
            maps.append(gaussian_targets(batch[key][:, arm].cpu(), h, w, sigma_px) * on)
    return torch.stack(maps, 1)


def per_map_losses(logits: torch.Tensor, target: torch.Tensor, config: BiFoldConfig
                   ) -> torch.Tensor:
    """(B, M) loss of each sample's each map: the mean BCE over its pixels (with logits,
    or torch's clamped BCE on the sigmoid), or its cross-entropy over the pixels."""
    if config.heatmap_loss == "cross_entropy":
        return torch.stack([heatmap_cross_entropy(logits[:, m], target[:, m])
                            for m in range(logits.shape[1])], 1)
    if config.loss_input == "sigmoid":
        with torch.autocast(logits.device.type, enabled=False):
            return F.binary_cross_entropy(torch.sigmoid(logits.float()), target.float(),
                                          reduction="none").mean((-2, -1))
    return F.binary_cross_entropy_with_logits(logits, target, reduction="none").mean((-2, -1))


def two_arm_loss(logits: torch.Tensor, batch: dict[str, Any], config: BiFoldConfig
                 ) -> torch.Tensor:
    """The four maps' loss (module docstring). "zeros": `map_losses` over all four maps
    (one mean, or the sum of the maps' BCEs as the official `_bimanual_loss`; the
    cross-entropy is refused by the config). "ignored": the same per-map losses, only the
    acting arms' maps, averaged over them (per map for the "mean" BCE, else per arm)."""
    h, w = logits.shape[-2:]
    target = two_arm_targets(batch, h, w, config.sigma_px).to(logits.device, logits.dtype)
    if config.idle_maps == "zeros":
        if config.loss_input == "logits" and config.loss_maps == "mean":
            return F.binary_cross_entropy_with_logits(logits, target)
        total = per_map_losses(logits, target, config).mean(0).sum()
        return total if config.loss_maps == "sum" else total / logits.shape[1]
    active = batch["arm_active"].to(logits.device, torch.bool)
    weights = active.repeat_interleave(2, 1).to(torch.float32)  # (B, 4): each arm's 2 maps
    losses = per_map_losses(logits, target, config).float()
    per_map = config.heatmap_loss == "bce" and config.loss_maps == "mean"
    count = weights.sum() if per_map else weights.sum() / 2
    return (losses * weights).sum() / count.clamp(min=1)


def loss_function(config: BiFoldConfig) -> LossFn:
    """The (pick, place) logits' loss against the Gaussian targets (`map_losses`), or
    with arms "both" the four maps' (`two_arm_loss`)."""

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        logits = forward_batch(model, batch)
        if config.arms == "both":
            return two_arm_loss(logits, batch, config)
        h, w = logits.shape[-2:]
        pick = gaussian_targets(batch["pick_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        place = gaussian_targets(batch["place_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        target = torch.stack([pick, place], 1).to(logits.device, logits.dtype)
        return map_losses(logits, target, config)

    return loss_fn
