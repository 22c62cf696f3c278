"""What BiFold's network reads for a batch of observations, laid out as a training sample
holds it (baselines/common/data.py `context_window`): the current RGB, the context
keyframes' RGB padded at the oldest end, and which context slots are filled."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from baselines.common.data import context_window
from harness.types import Observation


def _chw(rgb: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1)))


def observation_inputs(observations: Sequence[Observation], context_frames: int
                       ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(rgb (B, 3, H, W) uint8, context_rgb (B, C, 3, H, W) uint8, context_valid (B, C))."""
    rgb, ctx, valid = [], [], []
    for observation in observations:
        h, w = observation.rgb.shape[:2]
        window, filled = context_window(observation.context, context_frames)
        frames = torch.zeros(context_frames, 3, h, w, dtype=torch.uint8)
        for slot, frame in enumerate(window):
            if frame is not None:
                frames[slot] = _chw(frame.rgb)
        rgb.append(_chw(observation.rgb))
        ctx.append(frames)
        valid.append(torch.from_numpy(filled))
    return torch.stack(rgb), torch.stack(ctx), torch.stack(valid)
