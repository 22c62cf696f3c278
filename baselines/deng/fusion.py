"""The official code's fusion transformer (fusion_block "vit"), beside the shared one.

Deng et al.'s Model/model.py `Transformer` is the ViT-style encoder of vit-pytorch: per
layer, x + Attention(LayerNorm(x)) then x + FeedForward(LayerNorm(x)); the attention's
q, k and v come from one bias-free linear layer of heads x (width / heads) outputs, its
output through a linear layer with a bias; the feed-forward is Linear, GELU, Linear; no
LayerNorm after the last layer. torch's TransformerEncoderLayer (baselines/common/
fusion.py, fusion_block "torch") gives q, k and v biases, so it is not the same
function. Attention here is `scaled_dot_product_attention` (the same softmax(q k^T /
sqrt(d)) v), with an optional key padding mask: the official code attends every token.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from baselines.common.options import FusionOptions


class ViTBlock(nn.Module):
    """One pre-norm layer: attention, then the feed-forward, each with a residual."""

    def __init__(self, width: int, heads: int, hidden: int, dropout: float) -> None:
        super().__init__()
        self.heads = heads
        self.attn_norm = nn.LayerNorm(width)
        self.to_qkv = nn.Linear(width, 3 * width, bias=False)
        self.to_out = nn.Linear(width, width)
        self.ff_norm = nn.LayerNorm(width)
        self.ff = nn.Sequential(nn.Linear(width, hidden), nn.GELU(), nn.Dropout(dropout),
                                nn.Linear(hidden, width))
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, pads: torch.Tensor | None) -> torch.Tensor:
        b, n, d = x.shape
        q, k, v = (t.reshape(b, n, self.heads, d // self.heads).transpose(1, 2)
                   for t in self.to_qkv(self.attn_norm(x)).chunk(3, -1))
        mask = None if pads is None else ~pads[:, None, None, :]  # True = attend
        out = F.scaled_dot_product_attention(
            q, k, v, attn_mask=mask, dropout_p=self.dropout.p if self.training else 0.0)
        x = x + self.dropout(self.to_out(out.transpose(1, 2).reshape(b, n, d)))
        return x + self.dropout(self.ff(self.ff_norm(x)))


class ViTFusion(nn.Module):
    """`fusion_layers` ViTBlocks of `width`; called as the shared encoder is, with
    `src_key_padding_mask` (True = a key no query may attend to, or None)."""

    def __init__(self, config: FusionOptions, width: int) -> None:
        super().__init__()
        hidden = int(width * config.mlp_ratio)
        self.layers = nn.ModuleList(
            ViTBlock(width, config.fusion_heads, hidden, config.fusion_dropout)
            for _ in range(config.fusion_layers))

    def forward(self, x: torch.Tensor, src_key_padding_mask: torch.Tensor | None = None
                ) -> torch.Tensor:
        for layer in self.layers:
            x = layer(x, src_key_padding_mask)
        return x
