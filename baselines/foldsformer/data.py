"""Training samples for Foldsformer: the shared DemoTorchDataset's (baselines/common/data.py,
with subgoals, no context), reduced to what the network reads, all fixed-size so the
default collation stacks them:

    frames (1 + S, H, W) float32     the current frame and the S = subgoal_slots subgoal
                                     frames as heights (baselines/foldsformer/inputs.py)
    frames_valid (S,) bool           the filled subgoal slots
    mask (H, W) bool                 the current cloth mask
    pick_px, place_px (2, 2) float32, arm_active (2,) bool: the per-arm labels

The frames are built from the sample's own depth and subgoals after the shared
augmentation, which moves the frame, its subgoals and the labels together, so they agree
as they do in evaluation, where the subgoals come from the oracle's rollout of the same
episode under the same camera.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from baselines.common.data import DemoTorchDataset, SampleView
from baselines.foldsformer.config import FoldsformerConfig
from baselines.foldsformer.inputs import frame_stack

KEYS = ("mask", "pick_px", "place_px", "arm_active", "task", "step")


class FoldsformerSamples(SampleView):
    """A DemoTorchDataset's samples as Foldsformer's frame stacks and labels."""

    def __init__(self, base: DemoTorchDataset, config: FoldsformerConfig) -> None:
        if not base.with_subgoals:
            raise ValueError("FoldsformerSamples needs a DemoTorchDataset built with "
                             "with_subgoals=True")
        super().__init__(base)
        self.config = config

    def __getitem__(self, index: int) -> dict[str, Any]:
        sample = self.base.arrays_at(index)
        frames, valid = frame_stack(sample["depth"], sample["subgoals"],
                                    self.camera(index).eye_height, self.config.height_scale_m,
                                    self.config.subgoal_slots)
        return {"frames": torch.from_numpy(frames), "frames_valid": torch.from_numpy(valid),
                **{k: torch.from_numpy(sample[k]) if isinstance(sample[k], np.ndarray)
                   else sample[k] for k in KEYS}}
