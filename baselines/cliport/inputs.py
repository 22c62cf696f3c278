"""The one image-to-input function training and acting share: an observation's (or a
training sample's) RGB and metric depth -> the network's RGB and height map.

CLIPort's dataset and agent build their input with one function (`get_image`: colour and
height maps); here the frames already come from the shared observation builder
(`harness.protocol.demo_observations`, baselines/common/data.py), so both paths hold the same
arrays, and this function turns them into tensors the same way for both. The camera looks
straight down (harness/camera.py), so a point's depth along the optical axis is
`eye_height - height`: the height above the table is exact, with no heightmap
reprojection.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from harness.camera import Camera
from harness.types import Observation

CM = 100.0  # heights in centimetres: a fold changes them by about 1 (docs/cliport.md)


def height_map(depth: np.ndarray | torch.Tensor, camera: Camera) -> torch.Tensor:
    """(H, W) float32 height above the table in cm; non-finite depths (no return) and
    points below the table give 0."""
    d = torch.as_tensor(np.asarray(depth, np.float32))
    height = (camera.eye_height - d) * CM
    return torch.where(torch.isfinite(height), height, 0.0).clamp(min=0.0)


def network_inputs(rgb: np.ndarray | torch.Tensor, depth: np.ndarray | torch.Tensor,
                   camera: Camera) -> dict[str, torch.Tensor]:
    """{"rgb": (3, H, W) uint8, "height": (H, W) float32} from an (H, W, 3) uint8 array
    (an observation's) or a (3, H, W) uint8 tensor (a training sample's)."""
    image = torch.as_tensor(np.asarray(rgb))
    if image.ndim != 3 or 3 not in (image.shape[0], image.shape[-1]):
        raise ValueError(f"rgb must be (H, W, 3) or (3, H, W) (got {tuple(image.shape)})")
    if image.shape[0] != 3:
        image = image.permute(2, 0, 1)
    return {"rgb": image.contiguous(), "height": height_map(depth, camera)}


def observation_batch(observations: Sequence[Observation]) -> dict[str, torch.Tensor]:
    """Observations as one batch: rgb (B, 3, H, W), height (B, H, W)."""
    inputs = [network_inputs(o.rgb, o.depth, o.camera) for o in observations]
    return {k: torch.stack([x[k] for x in inputs]) for k in ("rgb", "height")}
