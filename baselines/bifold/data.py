"""BiFold's training samples: the shared DemoTorchDataset's (baselines/common/data.py), as
they are unless the config asks for the official code's input pipeline (bifold/data/
processor.py `Processor`), which this view then rebuilds from the unaugmented arrays in
the official order: background painted grey, context padded at the end with white
frames, then one rotation and shift for the frames and the labels.

The official augmentation (`Processor._spatial_augmentation`), under `augment_draw`
"official": the angle (degrees) and both shifts (pixels) each drawn from [-5, 6), up to 5
draws until every label stays inside the image, else none; the images resampled nearest
with the normalised value 0 (grey 127.5, rounded to 128 here) outside. torchvision's
`affine` turns the image clockwise by the angle while `_aug_pixel` turns the labels
counter-clockwise by it: under `augment_labels` "reversed" the labels here turn the
opposite way from the images, as theirs do ("with_image" fixes it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from torch.utils.data import Dataset

from baselines.bifold.config import BiFoldConfig
from baselines.bifold.inputs import WHITE, paint_background
from baselines.common.augment import (
    draw_interval_transform,
    draw_transform,
    transform_images,
    transform_points,
)
from baselines.common.data import DemoTorchDataset, SampleView

OFFICIAL_RANGE = (-5.0, 6.0)  # bifold/conf/processor/default.yaml, both augmentations
OFFICIAL_REDRAWS = 5  # its max_augmentation_trials
SYMMETRIC_REDRAWS = 8  # the shared dataset's (baselines/common/data.py)
OFFICIAL_FILL = 127.5  # 0 after SigLIP's normalisation (x / 127.5 - 1)
IMAGE_KEYS = ("rgb", "depth", "mask")
CONTEXT_KEYS = ("context_rgb", "context_depth", "context_mask")


def official_pipeline(config: BiFoldConfig) -> bool:
    """Whether `config` asks for anything the shared samples do not give as they are."""
    return (config.background != "rgb" or config.context_pad != "oldest"
            or config.augment_draw != "symmetric" or config.augment_labels != "with_image")


def samples(base: DemoTorchDataset, config: BiFoldConfig) -> Dataset:
    """The shared samples themselves, or the official pipeline's view of them."""
    return BiFoldSamples(base, config) if official_pipeline(config) else base


class BiFoldSamples(SampleView):
    """The shared samples rebuilt in the official processor's order (module docstring)."""

    def __init__(self, base: DemoTorchDataset, config: BiFoldConfig) -> None:
        super().__init__(base)
        self.config = config

    def __getitem__(self, index: int) -> dict[str, Any]:
        base = self.base
        if not -len(base) <= index < len(base):
            raise IndexError(f"sample {index} out of range for {len(base)} samples")
        index %= len(base)
        arrays = base.arrays(index, None)
        valid = np.asarray(arrays["context_valid"], bool)
        if self.config.background == "grey":
            arrays["rgb"] = paint_background(arrays["rgb"], arrays["mask"])
            arrays["context_rgb"] = [paint_background(x, m) if ok else x for x, m, ok in
                                     zip(arrays["context_rgb"], arrays["context_mask"], valid,
                                         strict=True)]
        if self.config.context_pad == "end":
            self._pad_at_end(arrays, valid)
        if base.augment:
            self._augment(arrays, index)
        return base.tensors(arrays)

    @staticmethod
    def _pad_at_end(arrays: dict[str, Any], valid: np.ndarray) -> None:
        order = [i for i in range(len(valid)) if valid[i]]
        pad = len(valid) - len(order)
        for key in (*CONTEXT_KEYS, "context_instructions"):
            frames = arrays[key]
            kept = [frames[i] for i in order]
            blank = {"context_rgb": lambda x: np.full_like(x, WHITE),
                     "context_instructions": lambda x: ""}.get(key, np.zeros_like)
            arrays[key] = kept + [blank(frames[0]) for _ in range(pad)]
        arrays["context_valid"] = np.arange(len(valid)) < len(order)

    def _draw(self, index: int, labels: np.ndarray, h: int, w: int
              ) -> tuple[float, float, tuple[float, float]] | None:
        """(image angle, label angle, shift) in the package's convention (positive =
        counter-clockwise as displayed), or None when every draw moves a label out."""
        base, official = self.base, self.config.augment_draw == "official"
        rng = np.random.default_rng([base.seed, base.epoch, index])
        for _ in range(OFFICIAL_REDRAWS if official else SYMMETRIC_REDRAWS):
            if official:  # theirs turns the image clockwise by the drawn angle
                drawn, shift = draw_interval_transform(rng, *OFFICIAL_RANGE)
                angle = -drawn
            else:
                angle, shift = draw_transform(rng, base.max_rotation_deg, base.max_shift_px)
            label_angle = -angle if self.config.augment_labels == "reversed" else angle
            moved = transform_points(labels, label_angle, shift, h, w)
            # theirs keeps integer pixel coordinates in [0, size - 1): centres here
            margin = 0.5 if official else 0.0
            if np.all((moved >= margin) & (moved < np.array([w, h]) - margin)):
                return angle, label_angle, shift
        return None

    def _augment(self, arrays: dict[str, Any], index: int) -> None:
        h, w = arrays["depth"].shape
        active = np.asarray(arrays["arm_active"], bool)
        labels = np.concatenate([arrays["pick_px"][active], arrays["place_px"][active]])
        drawn = self._draw(index, labels, h, w)
        if drawn is None:
            return
        angle, label_angle, shift = drawn
        official = self.config.augment_draw == "official"
        groups = [(key, [arrays[key]]) for key in IMAGE_KEYS]
        groups += [(key, list(arrays[key])) for key in CONTEXT_KEYS]
        images = [image for _, group in groups for image in group]
        moved = iter(transform_images(images, angle, shift,
                                      uint8_mode="nearest" if official else "bilinear",
                                      uint8_fill=OFFICIAL_FILL if official else None))
        for key, group in groups:
            frames = [next(moved) for _ in group]
            arrays[key] = frames[0] if key in IMAGE_KEYS else frames
        for key in ("pick_px", "place_px"):
            arrays[key] = arrays[key].copy()
            arrays[key][active] = transform_points(arrays[key][active], label_angle, shift,
                                                   h, w)
