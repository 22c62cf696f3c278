"""What BiFold's network reads for a batch of observations, laid out as a training sample
holds it (baselines/common/data.py `context_window`): the current RGB, the context
keyframes' RGB padded at the oldest end, and which context slots are filled.

Two options of the config change the frames (baselines/bifold/config.py), alike here and
in training (baselines/bifold/data.py): `context_pad` "end" puts the filled slots first and
the padded ones last, white (the official processor's dummy frame: ones after SigLIP's
normalisation, bifold/data/processor.py `Processor._process_context`), and `background`
"grey" paints every pixel off a frame's cloth mask 77 (`Processor.__call__`, which does so
for the current and each context frame before its transforms).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from baselines.bifold.config import BiFoldConfig
from baselines.common.data import context_window
from harness.types import Observation

GREY = 77  # the official processor's background value
WHITE = 255  # a padded context slot under context_pad "end"


def _chw(rgb: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1)))


def paint_background(rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 with the pixels off `mask` set to the official grey."""
    return np.where(np.asarray(mask, bool)[..., None], rgb, np.uint8(GREY)).astype(np.uint8)


def pad_at_end(frames: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(C, ...) context slots padded at the oldest end -> the filled slots first, in
    order, and the padded ones last filled WHITE; and the (C,) valid flags to match."""
    filled = int(valid.sum())
    out = torch.full_like(frames, WHITE)
    out[:filled] = frames[valid]
    return out, torch.arange(len(valid)) < filled


def observation_inputs(observations: Sequence[Observation], context_frames: int,
                       config: BiFoldConfig | None = None
                       ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(rgb (B, 3, H, W) uint8, context_rgb (B, C, 3, H, W) uint8, context_valid (B, C))."""
    grey = config is not None and config.background == "grey"
    at_end = config is not None and config.context_pad == "end"
    rgb, ctx, valid = [], [], []
    for observation in observations:
        h, w = observation.rgb.shape[:2]
        window, filled = context_window(observation.context, context_frames)
        frames = torch.zeros(context_frames, 3, h, w, dtype=torch.uint8)
        for slot, frame in enumerate(window):
            if frame is not None:
                image = paint_background(frame.rgb, frame.mask) if grey else frame.rgb
                frames[slot] = _chw(image)
        flags = torch.from_numpy(filled)
        if at_end:
            frames, flags = pad_at_end(frames, flags)
        current = (paint_background(observation.rgb, observation.mask) if grey
                   else observation.rgb)
        rgb.append(_chw(current))
        ctx.append(frames)
        valid.append(flags)
    return torch.stack(rgb), torch.stack(ctx), torch.stack(valid)
