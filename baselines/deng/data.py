"""Training samples for Deng et al.: the shared DemoTorchDataset's (baselines/common/data.py),
plus what the graph model reads, all fixed-size so the default collation stacks them:

    depth_input (2, H, W) float32    mask and height above the table (points.py)
    points (N, 3) float32, points_valid (N,) bool
                                     the sampled world points, padded to N = num_points
    pick_node (2,) int64             per arm ("left", "right"): the sampled point nearest
                                     the demonstrated pick's world point (0 if idle)

The graph is sampled from the sample's own depth and mask, so under augmentation (which
moves depth, mask and labels together) the points, the label and the pixels agree.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from baselines.common.data import DemoTorchDataset, SampleView
from baselines.deng.config import DengConfig
from baselines.deng.points import (
    depth_channels,
    graph_points,
    nearest_point,
    pad_points,
    pixel_point,
)
from harness.camera import Camera


def graph_inputs(depth: np.ndarray, mask: np.ndarray, camera: Camera, config: DengConfig
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(depth_input, padded points, valid) for one frame: what training and acting share."""
    points = graph_points(depth, mask, camera, config.voxel_size, config.num_points)
    padded, valid = pad_points(points, config.num_points)
    return depth_channels(depth, mask, camera), padded, valid


class DengSamples(SampleView):
    """A DemoTorchDataset's samples with the graph's inputs and pick-point labels."""

    def __init__(self, base: DemoTorchDataset, config: DengConfig) -> None:
        super().__init__(base)
        self.config = config

    def __getitem__(self, index: int) -> dict[str, Any]:
        sample = self.base.arrays_at(index)
        camera = self.camera(index)
        depth, mask = sample["depth"], sample["mask"]
        depth_input, points, valid = graph_inputs(depth, mask, camera, self.config)
        pick_node = np.zeros(2, np.int64)
        for arm in np.flatnonzero(sample["arm_active"]):
            target = pixel_point(sample["pick_px"][arm], depth, camera)
            pick_node[arm] = nearest_point(points[valid], target)
        return {**self.base.tensors(sample), "depth_input": torch.from_numpy(depth_input),
                "points": torch.from_numpy(points), "points_valid": torch.from_numpy(valid),
                "pick_node": torch.from_numpy(pick_node)}
