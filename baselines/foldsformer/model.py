"""The Foldsformer network: space-time attention over [current frame, subgoal frames],
then two conv decoders for the pick and place heatmaps.

Input (baselines/foldsformer/inputs.py): T = 1 + S height frames, slot 0 the current
frame, slots 1..S the subgoals in step order, and which subgoal slots are filled. Every
frame is resized to `image_size`, cut into patches (one linear patch embedding shared by
all frames) and given a learned position (patch) and time (slot) embedding. Each block
then runs, pre-norm and residual, as the paper's block does (docs/foldsformer.md):

    spatial    self-attention among the patches of each frame
    temporal   self-attention across the subgoal frames, per patch location (empty
               slots masked as keys)
    cross      the current frame's token at each patch location attends to the subgoal
               tokens there (empty slots masked): how the goal reaches the current frame
    mlp        per token

After a final LayerNorm, the current frame's tokens and the final goal's (the last filled
subgoal slot) are concatenated per patch, and two decoders, BiFold's 1x1-convolution
heatmap head (baselines/common/decoder.py, the same layout as Foldsformer's: 1x1
convolutions with x2 bilinear upsampling), give the pick and place logits at the input's
resolution. Attention is torch's nn.MultiheadAttention.

The `paper` preset computes the official code's network instead (docs/foldsformer.md,
"Against the official code"): `block="official"` runs the official blocks on flat
patch-major tokens (baselines/foldsformer/official_block.py) and reads out the first and
last N tokens (`token_layout="official"`); `decoder_activation="none"` leaves the
decoders' convolutions without activation, as the official Decoder; `weight_init=
"official"` initialises as the official Encoder.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from baselines.common.decoder import HeatmapDecoder
from baselines.foldsformer.config import FoldsformerConfig
from baselines.foldsformer.official_block import OfficialBlock, drop_path, official_init

__all__ = ["FoldsformerModel", "SpaceTimeBlock", "drop_path"]


def _attention(width: int, heads: int, dropout: float) -> nn.MultiheadAttention:
    return nn.MultiheadAttention(width, heads, dropout=dropout, batch_first=True)


class SpaceTimeBlock(nn.Module):
    """(B, T, N, D) tokens, (B, S) empty-slot mask -> (B, T, N D) (module docstring)."""

    def __init__(self, width: int, heads: int, mlp_ratio: float, dropout: float,
                 drop_path_rate: float) -> None:
        super().__init__()
        self.spatial_norm = nn.LayerNorm(width)
        self.spatial = _attention(width, heads, dropout)
        self.temporal_norm = nn.LayerNorm(width)
        self.temporal = _attention(width, heads, dropout)
        self.cross_query_norm = nn.LayerNorm(width)
        self.cross_key_norm = nn.LayerNorm(width)
        self.cross = _attention(width, heads, dropout)
        self.mlp_norm = nn.LayerNorm(width)
        hidden = int(width * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(width, hidden), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(hidden, width), nn.Dropout(dropout))
        self.drop_path_rate = drop_path_rate

    def _drop(self, residual: torch.Tensor) -> torch.Tensor:
        return drop_path(residual, self.drop_path_rate, self.training)

    def forward(self, x: torch.Tensor, empty: torch.Tensor) -> torch.Tensor:
        b, t, n, d = x.shape
        s = t - 1
        # spatial: within each frame
        h = self.spatial_norm(x).reshape(b * t, n, d)
        x = x + self._drop(self.spatial(h, h, h, need_weights=False)[0].reshape(b, t, n, d))
        # temporal: across the subgoals at each patch location
        goals = x[:, 1:].transpose(1, 2)  # (B, N, S, D)
        pad = empty[:, None, :].expand(b, n, s).reshape(b * n, s)
        h = self.temporal_norm(goals).reshape(b * n, s, d)
        moved = self.temporal(h, h, h, key_padding_mask=pad, need_weights=False)[0]
        goals = goals + self._drop(moved.reshape(b, n, s, d))
        # cross: the current frame's token at each location queries the subgoals there
        query = self.cross_query_norm(x[:, 0]).reshape(b * n, 1, d)
        keys = self.cross_key_norm(goals).reshape(b * n, s, d)
        seen = self.cross(query, keys, keys, key_padding_mask=pad, need_weights=False)[0]
        current = x[:, 0] + self._drop(seen.reshape(b, n, d))
        x = torch.cat([current[:, None], goals.transpose(1, 2)], 1)
        return x + self._drop(self.mlp(self.mlp_norm(x)))


class FoldsformerModel(nn.Module):
    """forward(frames (B, 1 + S, H, W), frames_valid (B, S)) -> (B, 2, H, W) logits
    (pick, place) at the input's resolution."""

    def __init__(self, config: FoldsformerConfig) -> None:
        super().__init__()
        self.config = config
        width = config.width
        self.grid = config.image_size // config.patch_size
        self.patches = self.grid**2
        self.patch_embed = nn.Conv2d(1, width, config.patch_size, stride=config.patch_size)
        self.position = nn.Parameter(torch.zeros(1, 1, self.patches, width))
        self.time = nn.Parameter(torch.zeros(1, config.frames, 1, width))
        official = config.weight_init == "official"
        for p in (self.position,) if official else (self.position, self.time):
            nn.init.trunc_normal_(p, std=0.02)  # the official time embedding stays zero
        rates = torch.linspace(0.0, config.drop_path, config.layers).tolist()
        if config.block == "official":
            self.blocks = nn.ModuleList(OfficialBlock(config, rate) for rate in rates)
        else:
            self.blocks = nn.ModuleList(
                SpaceTimeBlock(width, config.heads, config.mlp_ratio, config.dropout, rate)
                for rate in rates)
        if official:
            official_init(self.blocks)
        self.norm = nn.LayerNorm(width)
        self.pick = HeatmapDecoder(2 * width, config.patch_size, config.decoder_activation)
        self.place = HeatmapDecoder(2 * width, config.patch_size, config.decoder_activation)

    def tokens(self, frames: torch.Tensor) -> torch.Tensor:
        """(B, T, H, W) -> (B, T, N, width) embedded patches, resized to image_size."""
        b, t = frames.shape[:2]
        size = self.config.image_size
        x = frames.float()
        if tuple(x.shape[-2:]) != (size, size):
            x = F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False,
                              antialias=True)
        patches = self.patch_embed(x.reshape(b * t, 1, size, size)).flatten(2)
        return patches.transpose(1, 2).reshape(b, t, self.patches, -1) + self.position \
            + self.time

    def forward(self, frames: torch.Tensor, frames_valid: torch.Tensor) -> torch.Tensor:
        slots = self.config.frames - 1
        if frames.ndim != 4 or frames.shape[1] != 1 + slots:
            raise ValueError(f"frames must be (B, {1 + slots}, H, W): the current frame and "
                             f"{slots} subgoal slots (got {tuple(frames.shape)})")
        valid = frames_valid.to(torch.bool)
        if not bool(valid.any(1).all()):
            raise ValueError("every sample needs at least one subgoal frame")
        size = (int(frames.shape[-2]), int(frames.shape[-1]))
        x = self.tokens(frames)
        last = valid.long().sum(1)  # the final goal's slot (1-based among 1..S)
        if self.config.block == "official":
            features = self._official_features(x, last)
        else:
            for block in self.blocks:
                x = block(x, ~valid)
            x = self.norm(x)
            goal = x[torch.arange(x.shape[0], device=x.device), last]
            features = torch.cat([x[:, 0], goal], -1)
        return torch.stack([self.pick(features, size), self.place(features, size)], 1)

    def _official_features(self, x: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
        """(B, T, N, D) embedded frames -> (B, N, 2D) features through the official blocks
        on patch-major tokens: the first and last N tokens as the official Encoder reads
        them out (`token_layout="official"`), else the current frame's and the final
        goal's tokens."""
        b, t, n, d = x.shape
        x = x.transpose(1, 2).reshape(b, n * t, d)
        for block in self.blocks:
            x = block(x, t)
        x = self.norm(x)
        if self.config.token_layout == "official":
            return torch.cat([x[:, :n], x[:, -n:]], -1)
        x = x.reshape(b, n, t, d)
        goal = x[torch.arange(b, device=x.device), :, last]
        return torch.cat([x[:, :, 0], goal], -1)
