"""CLIPort's two streams and their lateral fusion (Shridhar et al., CoRL 2021).

    spatial   a ResNet on RGB-D (RGB, height above the table): an hourglass whose
              decoder gives, per level above the coarsest, a feature map (the laterals)
    semantic  CLIP's image tokens on a grid, then decoder stages that each resize to the
              next lateral's size, convolve, are multiplied by a projection of the
              sentence embedding (the first `lang_stages`), and are joined with that
              lateral by concatenation and a 1x1 convolution (lateral fusion)
    output    the sum of both streams' output maps (CLIPort's "add" fusion)

CLIPort's semantic stream is CLIP RN50, whose intermediate maps also feed its decoder as
U-Net skips. A ViT has one token grid, no pyramid, so those skips are absent here; the
spatial stream's decoder takes U-Net skips from its own encoder instead, so that the
laterals the semantic stream receives keep full-resolution detail. Every resize is to the
size of the map joined next, so odd sizes (a 33 px crop) need no special case. No
normalisation layers, as CLIPort's default (`batchnorm: False`).
"""

from __future__ import annotations

from itertools import pairwise

import torch
import torch.nn.functional as F
from torch import nn


def resize(x: torch.Tensor, size: tuple[int, int] | torch.Size) -> torch.Tensor:
    """Bilinear resize to `size` (H, W), a no-op when it already has that size."""
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    return F.interpolate(x, size=tuple(size), mode="bilinear", align_corners=False)


class ResidualBlock(nn.Module):
    """Two 3x3 convolutions with ReLU and a (projected) identity skip."""

    def __init__(self, inputs: int, outputs: int, stride: int = 1) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(inputs, outputs, 3, stride=stride, padding=1)
        self.conv2 = nn.Conv2d(outputs, outputs, 3, padding=1)
        self.skip = (nn.Identity() if inputs == outputs and stride == 1
                     else nn.Conv2d(inputs, outputs, 1, stride=stride))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.conv2(F.relu(self.conv1(x))) + self.skip(x))


class SpatialStream(nn.Module):
    """(B, C, H, W) RGB-D -> ((B, out, H, W) map, laterals coarse to fine).

    Level 0 is full resolution with widths[0] channels; level i has widths[i] at 1 / 2^i.
    The laterals are the decoder's maps at levels n-1, ..., 0 (widths[n-1], ..., widths[0]).
    """

    def __init__(self, in_channels: int, widths: list[int], out_channels: int) -> None:
        super().__init__()
        self.stem = nn.Sequential(nn.Conv2d(in_channels, widths[0], 3, padding=1), nn.ReLU())
        self.down = nn.ModuleList(ResidualBlock(a, b, stride=2)
                                  for a, b in pairwise(widths))
        # level i's decoder block takes the level below (widths[i+1]) and level i's skip
        self.up = nn.ModuleList(ResidualBlock(widths[i + 1] + widths[i], widths[i])
                                for i in reversed(range(len(widths) - 1)))
        self.head = nn.Conv2d(widths[0], out_channels, 1)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        skips = [self.stem(x)]
        for block in self.down:
            skips.append(block(skips[-1]))
        y, laterals = skips.pop(), []
        for block in self.up:
            skip = skips.pop()
            y = block(torch.cat([resize(y, skip.shape[-2:]), skip], 1))
            laterals.append(y)
        return self.head(y), laterals


class SemanticStream(nn.Module):
    """(B, D, g, g) CLIP token grid, laterals, (B, S) sentence -> (B, out, H, W) map at the
    finest lateral's size."""

    def __init__(self, token_dim: int, sentence_dim: int, widths: list[int],
                 lateral_widths: list[int], lang_stages: int, out_channels: int) -> None:
        super().__init__()
        self.conv_in = nn.Sequential(nn.Conv2d(token_dim, widths[0], 3, padding=1),
                                     nn.ReLU())
        ins = [widths[0], *widths[:-1]]
        self.convs = nn.ModuleList(nn.Conv2d(a, b, 3, padding=1)
                                   for a, b in zip(ins, widths, strict=True))
        self.lang = nn.ModuleList(nn.Linear(sentence_dim, w) for w in widths[:lang_stages])
        self.fuse = nn.ModuleList(nn.Conv2d(w + lat, w, 1)
                                  for w, lat in zip(widths, lateral_widths, strict=True))
        self.head = nn.Conv2d(widths[-1], out_channels, 1)

    def forward(self, grid: torch.Tensor, laterals: list[torch.Tensor],
                sentence: torch.Tensor) -> torch.Tensor:
        x = self.conv_in(grid)
        for i, (conv, fuse, lateral) in enumerate(zip(self.convs, self.fuse, laterals,
                                                      strict=True)):
            x = F.relu(conv(resize(x, lateral.shape[-2:])))
            if i < len(self.lang):  # language multiplied into the decoder stage
                x = x * self.lang[i](sentence)[:, :, None, None]
            x = F.relu(fuse(torch.cat([x, lateral], 1)))
        return self.head(x)


class TwoStream(nn.Module):
    """One of CLIPort's two-stream networks: the pick attention, the transport's key or its
    query. forward(rgbd, token grid, sentence) -> (B, out, H, W)."""

    def __init__(self, in_channels: int, token_dim: int, sentence_dim: int,
                 spatial_widths: list[int], semantic_widths: list[int], lang_stages: int,
                 out_channels: int) -> None:
        super().__init__()
        self.spatial = SpatialStream(in_channels, spatial_widths, out_channels)
        lateral_widths = list(reversed(spatial_widths[:-1]))
        self.semantic = SemanticStream(token_dim, sentence_dim, semantic_widths,
                                       lateral_widths, lang_stages, out_channels)

    def forward(self, rgbd: torch.Tensor, grid: torch.Tensor,
                sentence: torch.Tensor) -> torch.Tensor:
        spatial, laterals = self.spatial(rgbd)
        return spatial + self.semantic(grid, laterals, sentence)
