"""CLIPort's transport: rotated crops around the pick, cross-correlated with key features.

The query network sees the input cropped around the pick once per rotation (the
Transporter's "crop before network"), the crops turned by `rotation_angles` (baselines/
common/heatmaps.py `rotated_crops`: a positive angle turns the content counter-clockwise
as displayed). Each crop's features become a kernel slid over the key network's features
of the whole image; the place logits are over pixels x rotations, one softmax over all.
A peak in rotation bin r at pixel q says: the key features around q look like the pick's
neighbourhood turned by angle r.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from baselines.common.heatmaps import rotated_crops


def rotation_angles(n: int) -> list[float]:
    """n angles in degrees, evenly spread over a turn, starting at 0 (the unrotated bin)."""
    if n < 1:
        raise ValueError(f"the number of rotations must be at least 1 (got {n})")
    return [360.0 * i / n for i in range(n)]


def query_crops(images: torch.Tensor, picks_uv: torch.Tensor, size: int,
                rotations: int) -> torch.Tensor:
    """(B, C, H, W) images, (B, 2) pick points -> (B * A, C, size, size) crops, sample-major
    (all rotations of sample 0 first)."""
    crops = rotated_crops(images, picks_uv, size, rotation_angles(rotations))
    return crops.reshape(-1, *crops.shape[2:])


def correlate(keys: torch.Tensor, kernels: torch.Tensor) -> torch.Tensor:
    """(B, k, H, W) key features, (B, A, k, K, K) kernels (K odd) -> (B, A, H, W) logits.

    out[b, a, i, j] = sum over (c, p, q) of kernels[b, a, c, p, q] *
    keys[b, c, i + p - K//2, j + q - K//2] (zeros outside), so a kernel equal to the keys'
    own crop around a pixel peaks at that pixel. Each sample is correlated with its own
    kernels (a grouped convolution). Divided by sqrt(k K^2), as attention scales by
    sqrt(d): a sum of that many products of unit-scale features would otherwise start
    with logits of tens and a saturated softmax.
    """
    b, k, h, w = keys.shape
    if kernels.ndim != 5 or kernels.shape[0] != b or kernels.shape[2] != k:
        raise ValueError(f"kernels must be ({b}, A, {k}, K, K) (got {tuple(kernels.shape)})")
    a, size = kernels.shape[1], kernels.shape[-1]
    if size % 2 == 0 or kernels.shape[-2] != size:
        raise ValueError(f"kernels must be square and odd (got {tuple(kernels.shape[-2:])})")
    out = F.conv2d(keys.reshape(1, b * k, h, w), kernels.reshape(b * a, k, size, size),
                   padding=size // 2, groups=b)
    return out.reshape(b, a, h, w) / math.sqrt(k * size * size)
