"""BiFold's loss: BCE between the sigmoid heatmaps and the shared Gaussian targets (sigma
5 px, baselines/common/heatmaps.py) of the acting (right) arm's pick and place."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from baselines.bifold.config import BiFoldConfig
from baselines.common.heatmaps import gaussian_targets
from baselines.common.readout import RIGHT
from baselines.common.trainer import LossFn


def forward_batch(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
    """(B, 2, H, W) logits of a DemoTorchDataset batch."""
    return model(batch["rgb"], batch["instruction"], batch.get("context_rgb"),
                 batch.get("context_valid"))


def loss_function(config: BiFoldConfig) -> LossFn:
    """BCE of the (pick, place) logits against the Gaussian targets."""
    bce = nn.BCEWithLogitsLoss()

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        logits = forward_batch(model, batch)
        h, w = logits.shape[-2:]
        pick = gaussian_targets(batch["pick_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        place = gaussian_targets(batch["place_px"][:, RIGHT].cpu(), h, w, config.sigma_px)
        target = torch.stack([pick, place], 1).to(logits.device, logits.dtype)
        return bce(logits, target)

    return loss_fn
