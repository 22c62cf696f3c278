"""Training samples for CLIPort: the shared DemoTorchDataset's (baselines/common/data.py,
evaluation's observations, augmented), with the network's inputs built by the same
function acting uses (baselines/cliport/inputs.py):

    rgb (3, H, W) uint8, height (H, W) float32 cm above the table, plus every key of
    the shared sample (pick_px, place_px, arm_active, instruction, ...)

The height comes from the sample's own (augmented) depth, so it moves with the labels.

`augmentation: "perturb"` draws the official `utils.perturb` transform in place of the
shared one: a rotation about the image centre of N(0, perturb_theta_sigma) degrees and a
shift of N(0, min(H, W) / 6) pixels per axis, drawn again until the pick and the place
stay in the image (the official loop has no bound; after 1,000 draws the sample is taken
as it is). It is applied by the shared resampler (baselines/common/augment.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.cliport.config import CLIPortConfig
from baselines.cliport.inputs import network_inputs
from baselines.common.augment import transform_points
from baselines.common.data import DemoTorchDataset, SampleView

PERTURB_DRAWS = 1000
PERTURB_STREAM = 7  # keeps the perturb draws apart from the shared ones of the same sample


def perturb_transform(base: DemoTorchDataset, index: int, theta_sigma: float
                      ) -> tuple[float, tuple[float, float]] | None:
    """(angle_deg, (du, dv)) of sample `index` this epoch (module docstring)."""
    d, e, s = base.samples[index]
    step = base.episode(d, e).steps[s]
    h, w = step.image_shape
    labels = np.concatenate([step.arm_pick_px[step.arm_active],
                             step.arm_place_px[step.arm_active]])
    rng = np.random.default_rng([base.seed, base.epoch, index, PERTURB_STREAM])
    for _ in range(PERTURB_DRAWS):
        angle = float(rng.normal(0.0, theta_sigma))
        du, dv = rng.normal(0.0, min(h, w) / 6, size=2)
        moved = transform_points(labels, angle, (du, dv), h, w)
        if np.all((moved >= 0) & (moved < [w, h])):
            return angle, (float(du), float(dv))
    return None


class CLIPortSamples(SampleView):
    """A DemoTorchDataset's samples with CLIPort's inputs."""

    def __init__(self, base: DemoTorchDataset, config: CLIPortConfig | None = None) -> None:
        super().__init__(base)
        self.perturb = (config is not None and config.augmentation == "perturb"
                        and base.augment)
        self.theta_sigma = config.perturb_theta_sigma if config is not None else 0.0

    def __getitem__(self, index: int) -> dict[str, Any]:
        if self.perturb:
            index %= len(self)
            sample = self.base.sample(index, perturb_transform(self.base, index,
                                                               self.theta_sigma))
        else:
            sample = self.base[index]
        camera = self.camera(index)
        return {**sample, **network_inputs(sample["rgb"], sample["depth"], camera)}
