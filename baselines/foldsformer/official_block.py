"""The official code's space-time block (Murkey8895/foldsformer, Model/net.py `Block`), the
`paper` preset's (`block="official"`; docs/foldsformer.md, "Against the official code").

Tokens are flat, (B, N x T, D), in the official order: patch-major, frame-minor (einops
"b (h w t) m"), slot 0 of every patch the current frame. Each block, as the official one:

    spatial    x + drop(attn(norm(x))) within each frame
    temporal   drop(attn(norm(subgoals))) across the subgoal frames at each patch, then
               the `temporal_fc` linear (after the drop, as the official), added back
    fusion     drop(norm(attn(state, subgoals, subgoals))): the current frame's token at
               each patch queries the subgoal tokens there, neither normalised first; the
               norm is on the attention's output; logits over sqrt(width)
               (`fusion_scale="width"`) or sqrt(head width) ("head")
    mlp        x + drop(mlp(norm(x)))

Stochastic depth drops a whole (sample, frame) in the spatial step, (sample, patch) in
the temporal and fusion steps and a sample in the MLP, as the official reshapes before
its DropPath. No attention is masked: the official frames are never empty.

`token_layout="official"`: the official block adds the temporal residual to the tokens
`x[:, N:]` and the fusion residual to `x[:, :N]`, which in the patch-major order are not
the subgoal and current-frame tokens, and writes back [current (N); subgoals (N x S)],
which the next block reads as patch-major again. `paper` keeps that computation;
`token_layout="frames"` adds each residual to its own token. Attention runs in torch's
scaled_dot_product_attention (the official code's softmax(q k^T * scale) v).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from baselines.foldsformer.config import FoldsformerConfig


def drop_path(x: torch.Tensor, rate: float, training: bool) -> torch.Tensor:
    """Stochastic depth: each row (dim 0) dropped with probability `rate`, the kept ones
    scaled by 1 / (1 - rate); the identity in eval mode or at rate 0."""
    if rate == 0.0 or not training:
        return x
    keep = x.new_empty((x.shape[0],) + (1,) * (x.ndim - 1)).bernoulli_(1.0 - rate)
    return x * keep / (1.0 - rate)


def _heads(x: torch.Tensor, heads: int) -> torch.Tensor:
    b, n, d = x.shape
    return x.reshape(b, n, heads, d // heads).transpose(1, 2)


def _merge(x: torch.Tensor) -> torch.Tensor:
    b, h, n, dh = x.shape
    return x.transpose(1, 2).reshape(b, n, h * dh)


class SelfAttention(nn.Module):
    """The official `Attention`: one qkv linear without bias, heads, a projection with bias
    (names qkv, proj)."""

    def __init__(self, width: int, heads: int, dropout: float) -> None:
        super().__init__()
        self.heads = heads
        self.dropout = dropout
        self.qkv = nn.Linear(width, 3 * width, bias=False)
        self.proj = nn.Linear(width, width)
        self.proj_drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        q, k, v = (_heads(t, self.heads) for t in self.qkv(x).chunk(3, -1))
        out = F.scaled_dot_product_attention(q, k, v, dropout_p=self.dropout
                                             if self.training else 0.0)
        return self.proj_drop(self.proj(_merge(out)))


class FusionAttention(nn.Module):
    """The official `ScaledDotProductAttention`: separate q, k, v linears without bias, an
    output linear with bias (names fc_q, fc_k, fc_v, fc_o), logits over sqrt(width) or
    sqrt(head width) (`scale`)."""

    def __init__(self, width: int, heads: int, dropout: float, scale: str) -> None:
        super().__init__()
        self.heads = heads
        self.dropout = dropout
        self.scale = 1.0 / math.sqrt(width if scale == "width" else width // heads)
        self.fc_q = nn.Linear(width, width, bias=False)
        self.fc_k = nn.Linear(width, width, bias=False)
        self.fc_v = nn.Linear(width, width, bias=False)
        self.fc_o = nn.Linear(width, width)

    def forward(self, query: torch.Tensor, keys: torch.Tensor) -> torch.Tensor:
        q = _heads(self.fc_q(query), self.heads)
        k = _heads(self.fc_k(keys), self.heads)
        v = _heads(self.fc_v(keys), self.heads)
        out = F.scaled_dot_product_attention(q, k, v, scale=self.scale, dropout_p=self.dropout
                                             if self.training else 0.0)
        return self.fc_o(_merge(out))


class OfficialBlock(nn.Module):
    """(B, N x T, D) official-order tokens -> the same (module docstring)."""

    def __init__(self, config: FoldsformerConfig, drop_path_rate: float) -> None:
        super().__init__()
        width, heads, dropout = config.width, config.heads, config.dropout
        self.spatial_norm = nn.LayerNorm(width)
        self.spatial = SelfAttention(width, heads, dropout)
        self.temporal_norm = nn.LayerNorm(width)
        self.temporal = SelfAttention(width, heads, dropout)
        self.temporal_fc = nn.Linear(width, width)
        self.cross_norm = nn.LayerNorm(width)
        self.cross = FusionAttention(width, heads, dropout, config.fusion_scale)
        self.mlp_norm = nn.LayerNorm(width)
        hidden = int(width * config.mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(width, hidden), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(hidden, width), nn.Dropout(dropout))
        self.drop_path_rate = drop_path_rate
        self.misaligned = config.token_layout == "official"

    def _drop(self, residual: torch.Tensor) -> torch.Tensor:
        return drop_path(residual, self.drop_path_rate, self.training)

    def forward(self, x: torch.Tensor, frames: int) -> torch.Tensor:
        b, length, d = x.shape
        t, s = frames, frames - 1
        n = length // t
        # spatial: within each frame, dropped per (sample, frame)
        per_frame = x.reshape(b, n, t, d).transpose(1, 2).reshape(b * t, n, d)
        res = self._drop(self.spatial(self.spatial_norm(per_frame)))
        x = x + res.reshape(b, t, n, d).transpose(1, 2).reshape(b, n * t, d)
        # temporal: across the subgoals at each patch, dropped per (sample, patch)
        per_patch = x.reshape(b * n, t, d)
        state, goals = per_patch[:, :1], per_patch[:, 1:]
        res = self.temporal_fc(self._drop(self.temporal(self.temporal_norm(goals))))
        goals = (x[:, n:] + res.reshape(b, n * s, d)).reshape(b * n, s, d) \
            if self.misaligned else goals + res
        # fusion: the current frame's token queries the subgoals at its patch
        res = self._drop(self.cross_norm(self.cross(state, goals)))
        if self.misaligned:
            state = x[:, :n] + res.reshape(b, n, d)
            x = torch.cat([state, goals.reshape(b, n * s, d)], 1)
        else:
            x = torch.cat([state + res, goals], 1).reshape(b, n * t, d)
        return x + self._drop(self.mlp(self.mlp_norm(x)))


def official_init(blocks: nn.Module) -> None:
    """The official Encoder's initialisation of its blocks: every linear trunc-normal
    (std 0.02, cut at +-2) with zero bias, LayerNorms 1 and 0, and every block's
    temporal_fc zero (the official loop's first match is the ModuleList itself, so the
    first block's is zeroed too)."""
    for module in blocks.modules():
        if isinstance(module, nn.Linear):
            nn.init.trunc_normal_(module.weight, std=0.02)
            if module.bias is not None:
                nn.init.zeros_(module.bias)
        elif isinstance(module, nn.LayerNorm):
            nn.init.ones_(module.weight)
            nn.init.zeros_(module.bias)
    for module in blocks.modules():
        if isinstance(module, OfficialBlock):
            nn.init.zeros_(module.temporal_fc.weight)
            nn.init.zeros_(module.temporal_fc.bias)
