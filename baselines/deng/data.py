"""Training samples for Deng et al.: the shared DemoTorchDataset's (baselines/common/data.py),
plus what the graph model reads, all fixed-size so the default collation stacks them:

    depth_input (2, H, W) float32    mask and height above the table (points.py)
    points (N, 3) float32, points_valid (N,) bool
                                     the sampled world points, padded to N = num_points
    pick_node (2,) int64             per arm ("left", "right"): the sampled point nearest
                                     the demonstrated pick's world point (0 if idle)

The graph is sampled from the sample's own depth and mask, so under augmentation (which
moves depth, mask and labels together) the points, the label and the pixels agree; with
`graph_augment` "unaugmented" (the official dataset's) they come from the frame as
recorded while the image and the place label move.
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

# the stream of the farthest point sampling's random start (fps_start "random"), apart
# from the augmentation's, which is drawn from (seed, epoch, index) too
FPS_STREAM = 1


def graph_inputs(depth: np.ndarray, mask: np.ndarray, camera: Camera, config: DengConfig,
                 rng: np.random.Generator | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(depth_input, padded points, valid) for one frame: what training and acting share.
    `rng` draws the sampling's first voxel where fps_start is "random" (None: a fixed
    draw, so that acting is reproducible)."""
    return (depth_channels(depth, mask, camera, config.depth_input),
            *frame_points(depth, mask, camera, config, rng))


def frame_points(depth: np.ndarray, mask: np.ndarray, camera: Camera, config: DengConfig,
                 rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(padded points, valid) of one frame (`graph_inputs`)."""
    if config.fps_start == "random" and rng is None:
        rng = np.random.default_rng(0)
    points = graph_points(depth, mask, camera, config.voxel_size, config.num_points,
                          config.voxel_origin, rng if config.fps_start == "random" else None,
                          repeat=config.fewer_points == "repeat")
    return pad_points(points, config.num_points)


def pick_target(pick_px: np.ndarray, depth: np.ndarray, camera: Camera,
                config: DengConfig) -> np.ndarray:
    """The world point of a pick pixel: at its own depth, or (pick_label_depth
    "transposed") at the official `get_world_coord_from_pixel`'s depth[u, v]."""
    if config.pick_label_depth == "transposed":
        h, w = depth.shape
        row = min(max(int(np.floor(pick_px[0])), 0), h - 1)
        col = min(max(int(np.floor(pick_px[1])), 0), w - 1)
        return pixel_point(pick_px, float(depth[row, col]), camera)
    return pixel_point(pick_px, depth, camera)


class DengSamples(SampleView):
    """A DemoTorchDataset's samples with the graph's inputs and pick-point labels."""

    def __init__(self, base: DemoTorchDataset, config: DengConfig) -> None:
        super().__init__(base)
        self.config = config

    def __getitem__(self, index: int) -> dict[str, Any]:
        config = self.config
        sample = self.base.arrays_at(index)
        camera = self.camera(index)
        # graph_augment "unaugmented": the points and the pick label from the frame as
        # recorded, the image and the place label moved (the official dataset's)
        source = (self.base.arrays(index % len(self.base))
                  if config.graph_augment == "unaugmented" else sample)
        depth, mask = source["depth"], source["mask"]
        rng = (np.random.default_rng([self.base.seed, self.base.epoch, index, FPS_STREAM])
               if config.fps_start == "random" else None)
        points, valid = frame_points(depth, mask, camera, config, rng)
        depth_input = depth_channels(sample["depth"], sample["mask"], camera,
                                     config.depth_input)
        pick_node = np.zeros(2, np.int64)
        for arm in np.flatnonzero(source["arm_active"]):
            target = pick_target(source["pick_px"][arm], depth, camera, config)
            pick_node[arm] = nearest_point(points[valid], target)
        return {**self.base.tensors(sample), "depth_input": torch.from_numpy(depth_input),
                "points": torch.from_numpy(points), "points_valid": torch.from_numpy(valid),
                "pick_node": torch.from_numpy(pick_node)}
