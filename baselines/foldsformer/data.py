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

The official options (`paper`; docs/foldsformer.md, "Against the official code") change
two things here: `subgoal_layout="official"` puts the episode's first frame ahead of the
subgoals (read from the episode, moved by the sample's augmentation like its subgoals),
and `augment_frames="current"` augments as the official ClothDataSet: only the current
frame and the labels move, by an integer angle and shift each in [-5, 5] drawn from the
sample's (seed, epoch, index), the labels clipped to the image; the subgoals stay put.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from baselines.common.augment import transform_images, transform_points
from baselines.common.data import DemoTorchDataset, SampleView
from baselines.foldsformer.config import FoldsformerConfig
from baselines.foldsformer.inputs import config_frames, frame_stack

# the official ClothDataSet's augmentation: np.random.randint(-5, 6) degrees and pixels
OFFICIAL_AUGMENT = 5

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
        config = self.config
        transform = None
        if config.augment_frames == "current":
            sample = self._current_augmented(index)
        elif config.subgoal_layout == "official":
            index %= len(self)
            transform = self.base.transform(index)
            sample = self.base.arrays(index, transform)
        else:
            sample = self.base.arrays_at(index)
        eye = self.camera(index).eye_height
        if config.subgoal_layout == "steps" and config.frame_value == "height":
            frames, valid = frame_stack(sample["depth"], sample["subgoals"], eye,
                                        config.height_scale_m, config.subgoal_slots)
        else:
            start = self._start(index, transform) if config.subgoal_layout == "official" \
                else None
            frames, valid = config_frames(config, sample["depth"], sample["subgoals"], start,
                                          eye)
        return {"frames": torch.from_numpy(frames), "frames_valid": torch.from_numpy(valid),
                **{k: torch.from_numpy(sample[k]) if isinstance(sample[k], np.ndarray)
                   else sample[k] for k in KEYS}}

    def _start(self, index: int, transform: Any) -> np.ndarray:
        """The episode's first frame, under the sample's transform (None: unmoved)."""
        d, e, _ = self.base.samples[index % len(self)]
        start = np.asarray(self.base.episode(d, e).steps[0].depth, np.float32)
        if transform is None:
            return np.array(start)
        angle, shift = transform
        return transform_images([start], angle, shift)[0]

    def _current_augmented(self, index: int) -> dict[str, Any]:
        """The sample with only its current frame, mask and labels moved (module docstring);
        unmoved where the base does not augment (validation)."""
        sample = self.base.arrays(index % len(self), None)
        if not self.base.augment:
            return sample
        rng = np.random.default_rng([self.base.seed, self.base.epoch, index % len(self)])
        angle, du, dv = (float(v) for v in rng.integers(-OFFICIAL_AUGMENT, OFFICIAL_AUGMENT + 1,
                                                        size=3))
        h, w = sample["depth"].shape
        sample["depth"], sample["mask"] = transform_images([sample["depth"], sample["mask"]],
                                                           angle, (du, dv))
        active = sample["arm_active"]
        for key in ("pick_px", "place_px"):
            moved = transform_points(sample[key][active], angle, (du, dv), h, w)
            sample[key][active] = np.clip(moved, 0.5, [w - 0.5, h - 0.5])
        return sample
