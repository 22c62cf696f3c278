"""BiFold's heatmap decoder: 1x1 convolutions on the patch grid, x2 bilinear upsampling.

The paper's head (supplementary, "Modeling"): five 1x1 convolutions halving the channels
every two layers (768-384-384-192-192-1), each but the last followed by x2 bilinear
upsampling, so a 14 x 14 grid of 16-pixel patches comes back to 224 x 224. Here the number
of layers follows the patch size (log2(patch) upsamplings, one more convolution), which is
exactly the paper's head for patch 16, and a last resize covers an input size that is not
grid x 2^k.

`activation`: "relu" after every convolution but the last (this package's head), or
"none": the BiFold official code's `ConvDecoder` (bifold/models/modules.py), whose
convolutions and upsamplings follow each other with no nonlinearity, so its head is one
linear map of the tokens followed by upsampling.
"""

from __future__ import annotations

import math
from itertools import pairwise

import torch
import torch.nn.functional as F
from torch import nn


def decoder_channels(width: int, patch_size: int) -> list[int]:
    """[width, width/2, width/2, width/4, ..., 1]: halved every two layers."""
    ups = round(math.log2(patch_size))
    if 2**ups != patch_size:
        raise ValueError(f"the decoder needs a power-of-two patch size (got {patch_size})")
    convs = ups + 1
    return [width] + [max(width // 2 ** ((i + 2) // 2), 1) for i in range(convs - 1)] + [1]


ACTIVATIONS = ("relu", "none")


class HeatmapDecoder(nn.Module):
    """(B, N, D) current-image tokens on a g x g grid -> (B, H, W) logits."""

    def __init__(self, width: int, patch_size: int, activation: str = "relu") -> None:
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(f"decoder activation must be one of {', '.join(ACTIVATIONS)} "
                             f"(got {activation!r})")
        channels = decoder_channels(width, patch_size)
        self.convs = nn.ModuleList(nn.Conv2d(a, b, 1) for a, b in pairwise(channels))
        self.activation = activation

    def forward(self, tokens: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        b, n, d = tokens.shape
        g = math.isqrt(n)
        x = tokens.transpose(1, 2).reshape(b, d, g, g)
        for conv in self.convs[:-1]:
            x = conv(x)
            if self.activation == "relu":
                x = F.relu(x)
            x = F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)
        x = self.convs[-1](x)
        if tuple(x.shape[-2:]) != tuple(size):
            x = F.interpolate(x, size=size, mode="bilinear", align_corners=False)
        return x[:, 0]
