"""The fusion transformer a learned method runs over its modalities' tokens.

BiFold (baselines/bifold/model.py) and Deng et al. (baselines/deng/model.py) both fuse
with a pre-norm GELU transformer encoder, batch first, sized by the shared fusion options
(baselines/common/options.py `FusionOptions`); the token layout and the final LayerNorm
stay with each method. `PreNormTransformer` is the BiFold official code's own block
(bias-free q/k/v, its masking), which BiFold's `paper` preset fuses with.
"""

from __future__ import annotations

import torch
from torch import nn

from baselines.common.options import FusionOptions


def fusion_encoder(config: FusionOptions, width: int) -> nn.TransformerEncoder:
    """`config.fusion_layers` pre-norm encoder layers of `width`, `config.fusion_heads`
    heads and a feed-forward of `width * config.mlp_ratio`; no nested tensors (the key
    padding masks vary per sample)."""
    layer = nn.TransformerEncoderLayer(
        width, config.fusion_heads, dim_feedforward=int(width * config.mlp_ratio),
        dropout=config.fusion_dropout, activation="gelu", batch_first=True,
        norm_first=True)
    return nn.TransformerEncoder(layer, config.fusion_layers, enable_nested_tensor=False)


# the official fusion's fill for a masked attention score ("a very large number, not -inf,
# for stability"): a query row whose every key is masked then attends uniformly
MASKED_SCORE = -100000.0


class PreNormAttention(nn.Module):
    """Multi-head self-attention, its input layer-normed first, in the layout of the BiFold
    official code's fusion block (bifold/models/transformer.py `Attention` inside
    `PreNorm`): one bias-free q/k/v projection, dropout on the attention weights and
    after the output projection, and masks that fill the masked scores with -1e5 (not
    -inf: a row of only masked scores then softmaxes to uniform, as theirs does)."""

    def __init__(self, width: int, heads: int, dropout: float) -> None:
        super().__init__()
        if width % heads:
            raise ValueError(f"fusion width {width} is not a multiple of {heads} heads")
        self.heads = heads
        self.norm = nn.LayerNorm(width)
        self.qkv = nn.Linear(width, 3 * width, bias=False)
        self.out = nn.Linear(width, width)
        self.attn_drop = nn.Dropout(dropout)
        self.out_drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, key_padding_mask: torch.Tensor | None = None,
                query_mask: torch.Tensor | None = None) -> torch.Tensor:
        b, n, d = x.shape
        q, k, v = (t.reshape(b, n, self.heads, d // self.heads).transpose(1, 2)
                   for t in self.qkv(self.norm(x)).chunk(3, dim=-1))
        scores = q @ k.transpose(-1, -2) * (d // self.heads) ** -0.5
        if key_padding_mask is not None:
            scores = scores.masked_fill(key_padding_mask[:, None, None, :], MASKED_SCORE)
        if query_mask is not None:
            scores = scores.masked_fill(query_mask[:, None, :, None], MASKED_SCORE)
        weights = self.attn_drop(scores.softmax(-1))
        return self.out_drop(self.out((weights @ v).transpose(1, 2).reshape(b, n, d)))


class PreNormFeedForward(nn.Module):
    """LayerNorm, then Linear-GELU-Linear with dropout after each (the official
    `FeedForward` inside `PreNorm`)."""

    def __init__(self, width: int, hidden: int, dropout: float) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.net = nn.Sequential(nn.Linear(width, hidden), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(hidden, width), nn.Dropout(dropout))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(self.norm(x))


class PreNormBlock(nn.Module):
    def __init__(self, width: int, heads: int, hidden: int, dropout: float) -> None:
        super().__init__()
        self.attn = PreNormAttention(width, heads, dropout)
        self.ff = PreNormFeedForward(width, hidden, dropout)

    def forward(self, x: torch.Tensor, key_padding_mask: torch.Tensor | None = None,
                query_mask: torch.Tensor | None = None) -> torch.Tensor:
        x = x + self.attn(x, key_padding_mask, query_mask)
        return x + self.ff(x)



class PreNormTransformer(nn.Module):
    """The BiFold official code's fusion transformer (bifold/models/transformer.py
    `Transformer`): `fusion_layers` pre-norm blocks (bias-free q/k/v, GELU feed-forward of
    `width * mlp_ratio`), no final LayerNorm. It differs from `fusion_encoder`'s torch
    layers in the q/k/v bias and in the masks it takes: `key_padding_mask` (True = a key
    no query attends to, torch's convention) and `query_mask` (True = a query row whose
    scores are all masked, what the official code's attention mask does)."""

    def __init__(self, config: FusionOptions, width: int) -> None:
        super().__init__()
        hidden = int(width * config.mlp_ratio)
        self.layers = nn.ModuleList(
            PreNormBlock(width, config.fusion_heads, hidden, config.fusion_dropout)
            for _ in range(config.fusion_layers))

    def forward(self, x: torch.Tensor, key_padding_mask: torch.Tensor | None = None,
                query_mask: torch.Tensor | None = None) -> torch.Tensor:
        for layer in self.layers:
            x = layer(x, key_padding_mask, query_mask)
        return x
