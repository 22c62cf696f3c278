"""Training samples for CLIPort: the shared DemoTorchDataset's (baselines/common/data.py,
evaluation's observations, augmented), with the network's inputs built by the same
function acting uses (baselines/cliport/inputs.py):

    rgb (3, H, W) uint8, height (H, W) float32 cm above the table, plus every key of
    the shared sample (pick_px, place_px, arm_active, instruction, ...)

The height comes from the sample's own (augmented) depth, so it moves with the labels.
"""

from __future__ import annotations

from typing import Any

from baselines.cliport.inputs import network_inputs
from baselines.common.data import SampleView


class CLIPortSamples(SampleView):
    """A DemoTorchDataset's samples with CLIPort's inputs."""

    def __getitem__(self, index: int) -> dict[str, Any]:
        sample = self.base[index]
        camera = self.camera(index)
        return {**sample, **network_inputs(sample["rgb"], sample["depth"], camera)}
