"""The place decoder without a nonlinearity (place_relu False): the official ConvDecoder.

Deng et al.'s Model/model.py `ConvDecoder` is five 1x1 convolutions (512-256-256-128-128-1)
with x2 bilinear upsampling after each but the last, and no activation between them, so
the whole head is linear in the patch tokens up to the upsampling. The shared decoder
(baselines/common/decoder.py) puts a ReLU after each convolution but the last; this one
has its channels, layers and parameter names, and leaves the ReLU out.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from baselines.common.decoder import HeatmapDecoder


class LinearHeatmapDecoder(HeatmapDecoder):
    """(B, N, D) tokens on a g x g grid -> (B, H, W) logits, with no ReLU."""

    def forward(self, tokens: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
        b, n, d = tokens.shape
        g = math.isqrt(n)
        x = tokens.transpose(1, 2).reshape(b, d, g, g)
        for conv in self.convs[:-1]:
            x = F.interpolate(conv(x), scale_factor=2.0, mode="bilinear", align_corners=False)
        x = self.convs[-1](x)
        if tuple(x.shape[-2:]) != tuple(size):
            x = F.interpolate(x, size=size, mode="bilinear", align_corners=False)
        return x[:, 0]
