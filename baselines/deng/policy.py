"""Acting with a Deng et al. network: the pick is the most likely sampled point, mapped
back to a pixel through the observation's camera (and onto the cloth mask); the place is
the argmax of the place heatmap, unconstrained."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from baselines.common.heatmaps import argmax_pixel, pixel_softmax
from baselines.common.policy import NetworkPolicy
from baselines.deng.config import DengConfig
from baselines.deng.data import graph_inputs
from baselines.deng.points import points_to_pixels, snap_to_mask
from harness.types import Action, Observation


class DengPolicy(NetworkPolicy):
    """Acts on the pick logits over the sampled points and the place heatmap."""

    policy_name = "deng"
    _last: dict[str, np.ndarray] | None = None  # the last act's picture maps (None: none)

    @property
    def deng_config(self) -> DengConfig:
        return self.model.config

    def outputs(self, observation: Observation
                ) -> tuple[np.ndarray, np.ndarray, torch.Tensor, torch.Tensor]:
        """(points (N, 3), valid (N,), pick logits (arms, N), place logits (arms, H, W))."""
        depth_input, points, valid = graph_inputs(observation.depth, observation.mask,
                                                  observation.camera, self.deng_config)
        device = self.device
        with torch.no_grad():
            pick, place = self.model(torch.from_numpy(depth_input)[None].to(device),
                                     torch.from_numpy(points)[None].to(device),
                                     torch.from_numpy(valid)[None].to(device),
                                     [observation.instruction])
        return points, valid, pick[0].float().cpu(), place[0].float().cpu()

    def act(self, observation: Observation) -> Action:
        if self.deng_config.arms != 1:
            raise NotImplementedError("acting with two arms is not implemented yet "
                                      "(DengConfig.arms must be 1)")
        points, valid, pick, place = self.outputs(observation)
        node = int(torch.argmax(pick[0]))
        uv = snap_to_mask(points_to_pixels(points[node], observation.camera),
                          observation.mask)
        target = argmax_pixel(place[0])
        self._remember(observation, points, valid, pick[0], place[0])
        return Action.single((float(uv[0]), float(uv[1])), tuple(map(float, target)))

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        # one forward pass per observation: actions must not depend on the batching
        return [self.act(o) for o in observations]

    def _remember(self, observation: Observation, points: np.ndarray, valid: np.ndarray,
                  pick: torch.Tensor, place: torch.Tensor) -> None:
        """The picture hook's maps: each point's pick probability at its pixel."""
        h, w = observation.depth.shape
        pick_map = np.zeros((h, w), np.float32)
        probs = torch.softmax(pick, 0).numpy()
        uv = points_to_pixels(points[valid], observation.camera).astype(int)
        np.maximum.at(pick_map, (uv[:, 1], uv[:, 0]), probs[valid])
        if self.deng_config.place_loss == "cross_entropy":  # trained as one softmax
            place_map = pixel_softmax(place)
        else:  # trained as a sigmoid per pixel
            place_map = torch.sigmoid(place)
        self._last = {"pick": pick_map, "place": place_map.numpy()}

    def last_heatmaps(self) -> dict[str, Any] | None:
        """Pick probabilities splatted at the points' pixels, and the place map as trained:
        a sigmoid per pixel, or a softmax over the pixels with `place_loss` "cross_entropy"
        (harness/methods/base.py's picture hook)."""
        return self._last
