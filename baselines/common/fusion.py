"""The fusion transformer a learned method runs over its modalities' tokens.

BiFold (baselines/bifold/model.py) and Deng et al. (baselines/deng/model.py) both fuse
with a pre-norm GELU transformer encoder, batch first, sized by the shared fusion options
(baselines/common/options.py `FusionOptions`); the token layout and the final LayerNorm
stay with each method.
"""

from __future__ import annotations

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
