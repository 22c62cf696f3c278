"""Acting with a BiFold network: argmax of the sigmoid heatmaps, the pick snapped to the
cloth mask (baselines/common/heatmaps.py `argmax_pixels`), the place unconstrained."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from baselines.common.heatmaps import argmax_pixels
from baselines.common.policy import NetworkPolicy
from harness.types import Action, Observation


def observation_inputs(observation: Observation, context_frames: int
                       ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(rgb (1,3,H,W), context_rgb (1,C,3,H,W), context_valid (1,C)) laid out as
    baselines/common/data.py lays out a training sample: slots padded at the oldest end,
    the most recent keyframe last."""
    h, w = observation.rgb.shape[:2]
    frames = list(observation.context)[-context_frames:] if context_frames else []
    pad = context_frames - len(frames)
    rgb = torch.from_numpy(np.ascontiguousarray(observation.rgb.transpose(2, 0, 1)))[None]
    ctx = torch.zeros(1, context_frames, 3, h, w, dtype=torch.uint8)
    for i, frame in enumerate(frames):
        ctx[0, pad + i] = torch.from_numpy(np.ascontiguousarray(frame.rgb.transpose(2, 0, 1)))
    valid = (torch.arange(context_frames) >= pad)[None]
    return rgb, ctx, valid


class BiFoldPolicy(NetworkPolicy):
    """Acts on the (pick, place) logits of one forward pass per observation."""

    policy_name = "bifold"
    _last_maps: torch.Tensor | None = None  # (2, H, W) logits of the last act (None: none)

    def logits(self, observation: Observation) -> torch.Tensor:
        """(2, H, W) logits (pick, place) for one observation: the argmax is taken on
        these, not on the sigmoid, whose float32 values tie at 1.0 once saturated."""
        rgb, ctx, valid = observation_inputs(observation, self.model.context_frames)
        device = self.device
        with torch.no_grad():
            logits = self.model(rgb.to(device), [observation.instruction], ctx.to(device),
                                valid.to(device))
        return logits[0].float().cpu()

    def heatmaps(self, observation: Observation) -> torch.Tensor:
        """(2, H, W) sigmoid heatmaps (pick, place) for one observation."""
        return torch.sigmoid(self.logits(observation))

    def act(self, observation: Observation) -> Action:
        return self.act_batch([observation])[0]

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        # One forward pass per observation: floating-point sums may differ with the batch
        # size, and actions must not depend on which episodes share a batch.
        maps = torch.stack([self.logits(o) for o in observations])
        self._last_maps = maps[-1]
        masks = torch.from_numpy(np.stack([np.asarray(o.mask, bool) for o in observations]))
        picks = argmax_pixels(maps[:, 0], masks)
        places = argmax_pixels(maps[:, 1])
        return [Action.single(tuple(map(float, p)), tuple(map(float, q)))
                for p, q in zip(picks, places, strict=True)]

    def last_heatmaps(self) -> dict[str, Any] | None:
        """The sigmoid pick and place heatmaps of the last observation acted on (the
        picture hook of harness/methods/base.py; `harness render --heatmaps`)."""
        if self._last_maps is None:
            return None
        maps = torch.sigmoid(self._last_maps).numpy()
        return {"pick": maps[0], "place": maps[1]}
