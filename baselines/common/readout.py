"""Turning a network's outputs into actions, the way every learned method here does it.

The pick is the argmax of its map snapped to the cloth mask and the place the
unconstrained argmax (baselines/common/heatmaps.py `argmax_pixels`); the methods act with
the right arm, whose row in the dataset's per-arm labels is `RIGHT` (baselines/common/
data.py: arms are ("left", "right")). BiFold and Foldsformer read (pick, place) logit maps
with `heatmap_readout`; Deng et al. and CLIPort read their own outputs with the same
argmax. Each read-out also gives its decision margins, which let a batch of observations
go through one forward pass (baselines/common/policy.py).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from baselines.common.heatmaps import argmax_pixels
from harness.types import Action, Observation

RIGHT = 1  # the acting arm's row in the dataset's per-arm labels ("left", "right")

Maps = dict[str, np.ndarray]  # the picture hook's {"pick": HxW, "place": HxW}


@dataclass(frozen=True)
class Readout:
    """What a learner's `act` gives for a batch of observations.

    actions: one per observation. maps: the last observation's picture maps, on demand.
    scores: each argmax that chose the actions, as ((B, ...) scores, None or a bool mask
    of the entries it could choose); `margins` are theirs (baselines/common/policy.py acts
    alone again where one is small).
    """

    actions: list[Action]
    maps: Callable[[], Maps]
    scores: tuple[tuple[torch.Tensor, torch.Tensor | None], ...]

    @property
    def margins(self) -> torch.Tensor:
        """(B,) float64: per observation, the smallest margin of its argmaxes."""
        margins = torch.full((len(self.actions),), float("inf"), dtype=torch.float64)
        for scores, valid in self.scores:
            margins = torch.minimum(margins, decision_margins(scores, valid))
        return margins


def decision_margins(scores: torch.Tensor, valid: torch.Tensor | None = None) -> torch.Tensor:
    """(B, ...) scores -> (B,) float64: how far each row's maximum stands above the next
    smaller score, relative to the row's largest magnitude (at least 1).

    An argmax whose margin exceeds twice the relative difference between two computations
    of the scores chooses the same element in both. Entries equal to the maximum are not
    runners-up: in these networks they are copies of one computed number (the bilinear
    upsampling's clamped border), tied in every computation, and the first is taken in
    both. A NaN gives a NaN margin, which no threshold trusts. `valid` (the scores' shape,
    bool) leaves out entries no argmax can choose, such as padding."""
    flat = scores.detach().reshape(scores.shape[0], -1).double()
    if valid is not None:
        keep = valid.reshape(flat.shape).to(torch.bool)
        scale = torch.where(keep, flat.abs(), 0.0).amax(1)
        flat = torch.where(keep, flat, float("-inf"))
    else:
        scale = flat.abs().amax(1)
    top = flat.amax(1, keepdim=True)
    below = torch.where(flat < top, flat, float("-inf")).amax(1)
    return (top[:, 0] - below) / scale.clamp(min=1.0)


def masks_of(observations: Sequence[Observation]) -> torch.Tensor:
    """(B, H, W) bool cloth masks of the observations."""
    return torch.from_numpy(np.stack([np.asarray(o.mask, bool) for o in observations]))


def heatmap_readout(logits: torch.Tensor, observations: Sequence[Observation]) -> Readout:
    """The actions of (B, 2, H, W) (pick, place) logit maps, trained as a sigmoid per
    pixel: the argmax is taken on the logits, not on the sigmoid, whose float32 values
    tie at 1.0 once saturated."""
    picks = argmax_pixels(logits[:, 0], masks_of(observations))
    places = argmax_pixels(logits[:, 1])
    actions = [Action.single(tuple(map(float, p)), tuple(map(float, q)))
               for p, q in zip(picks, places, strict=True)]
    return Readout(actions, lambda: sigmoid_maps(logits[-1]),
                   ((logits[:, 0], None), (logits[:, 1], None)))


def sigmoid_maps(logits: torch.Tensor) -> Maps:
    """The picture hook's maps of one observation's (2, H, W) logits, trained as a sigmoid
    per pixel (harness/methods/base.py `last_heatmaps`)."""
    maps = torch.sigmoid(logits).numpy()
    return {"pick": maps[0], "place": maps[1]}
