"""Training samples for CLIPort: the shared DemoTorchDataset's (baselines/common/data.py,
evaluation's observations, augmented), with the network's inputs built by the same
function acting uses (baselines/cliport/inputs.py):

    rgb (3, H, W) uint8, height (H, W) float32 cm above the table, plus every key of
    the shared sample (pick_px, place_px, arm_active, instruction, ...)

The height comes from the sample's own (augmented) depth, so it moves with the labels.
"""

from __future__ import annotations

from typing import Any

from torch.utils.data import Dataset

from baselines.cliport.inputs import network_inputs
from baselines.common.data import DemoTorchDataset
from harness.camera import Camera


class CLIPortSamples(Dataset):
    """A DemoTorchDataset's samples with CLIPort's inputs."""

    def __init__(self, base: DemoTorchDataset) -> None:
        self.base = base

    def __len__(self) -> int:
        return len(self.base)

    def set_epoch(self, epoch: int) -> None:
        self.base.set_epoch(epoch)

    def camera(self, index: int) -> Camera:
        d, e, _ = self.base.samples[index]
        return Camera(**self.base.episode(d, e).camera)

    def __getitem__(self, index: int) -> dict[str, Any]:
        sample = self.base[index]
        camera = self.camera(index % len(self))
        return {**sample, **network_inputs(sample["rgb"], sample["depth"], camera)}
