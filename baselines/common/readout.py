"""Turning a network's outputs into actions, the way every learned method here does it.

The pick is the argmax of its map snapped to the cloth mask and the place the
unconstrained argmax (baselines/common/heatmaps.py `argmax_pixels`); a one-arm method acts
with the right arm, whose row in the dataset's per-arm labels is `RIGHT` (baselines/common/
data.py: arms are ("left", "right")); a two-arm one reads each arm's maps the same way and
chooses the acting arms as baselines/common/arms.py says. BiFold and Foldsformer read
(pick, place) logit maps with `heatmap_actions`; Deng et al. and CLIPort read their own
outputs with the same argmax.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from baselines.common.heatmaps import argmax_pixels
from harness.types import Action, Observation

# rows of the dataset's per-arm labels ("left", "right"); a one-arm model's arm is RIGHT
LEFT, RIGHT = 0, 1

Maps = dict[str, np.ndarray]  # the picture hook's {"pick": HxW, "place": HxW}


def masks_of(observations: Sequence[Observation]) -> torch.Tensor:
    """(B, H, W) bool cloth masks of the observations."""
    return torch.from_numpy(np.stack([np.asarray(o.mask, bool) for o in observations]))


def heatmap_actions(logits: torch.Tensor, observations: Sequence[Observation]
                    ) -> list[Action]:
    """One action per observation from (B, 2, H, W) (pick, place) logits: the argmax is
    taken on the logits, not on the sigmoid, whose float32 values tie at 1.0 once
    saturated."""
    picks = argmax_pixels(logits[:, 0], masks_of(observations))
    places = argmax_pixels(logits[:, 1])
    return [Action.single(tuple(map(float, p)), tuple(map(float, q)))
            for p, q in zip(picks, places, strict=True)]


def sigmoid_maps(logits: torch.Tensor) -> Maps:
    """The picture hook's maps of one observation's (2, H, W) logits, trained as a sigmoid
    per pixel (harness/methods/base.py `last_heatmaps`)."""
    maps = torch.sigmoid(logits).numpy()
    return {"pick": maps[0], "place": maps[1]}
