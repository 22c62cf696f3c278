"""The sentence embedding CLIPort multiplies into its decoder: one vector per instruction.

CLIPort took CLIP's sentence embedding (the end-of-text token's feature through CLIP's text
projection). Here a CLIP text tower is loaded as `CLIPTextModelWithProjection` (from a
full CLIP checkpoint it reads the text half and the projection), and its sentence is the
last unpadded token, the end-of-text token, through `text_projection`; any other encoder
(the bundled MiniLM of `small`, a BERT) gives the mean of its unpadded tokens, its own
sentence embedding. Loading and the per-instruction cache of a frozen tower are the shared
ones (baselines/common/text.py).

`sentence_pooling="attention"` (the `small` preset) reads the frozen tokens with one
learned transformer layer instead. MiniLM's mean embedding all but loses word order, and
the cloth instructions differ by it: "fold it from left to right" and "... from right to
left" have a cosine similarity of 0.999, as have Triangle's "fold the top right corner
towards the bottom left" and its reverse (measured with the bundled MiniLM). A linear
probe on the mean embeddings of 36 "from A to B" instructions stayed at chance (50 %)
after 60 Adam steps, the learned layer reached 100 % in 40 (docs/cliport.md, "The
sentence"; benchmarks/loss_and_sentence_scales.py prints the figures). CLIP's end-of-text
token comes out of a causal transformer and keeps the order; `paper` pools natively.
"""

from __future__ import annotations

import torch
from torch import nn

from baselines.cliport.config import CLIPortConfig
from baselines.common.text import TextEncoder, load_text_tower


def attention_heads(dim: int) -> int:
    """The most heads, of 8, 4, 2 and 1, that divide `dim`."""
    return next(h for h in (8, 4, 2, 1) if dim % h == 0)


class AttentionPooling(nn.Module):
    """(B, L, D) tokens, (B, L) pads -> (B, D): a learned class token and learned position
    embeddings, one pre-norm transformer layer, the class token's output normalised."""

    def __init__(self, dim: int, max_length: int) -> None:
        super().__init__()
        self.cls = nn.Parameter(torch.zeros(1, 1, dim))
        self.pos = nn.Parameter(torch.zeros(1, max_length + 1, dim))
        nn.init.trunc_normal_(self.pos, std=0.02)
        self.layer = nn.TransformerEncoderLayer(dim, attention_heads(dim), 2 * dim,
                                                dropout=0.0, batch_first=True,
                                                norm_first=True)
        self.norm = nn.LayerNorm(dim)

    def forward(self, tokens: torch.Tensor, pads: torch.Tensor) -> torch.Tensor:
        b, length, _ = tokens.shape
        x = torch.cat([self.cls.expand(b, 1, -1).to(tokens.dtype), tokens], 1)
        x = x + self.pos[:, :length + 1].to(tokens.dtype)
        mask = torch.cat([pads.new_zeros(b, 1), pads], 1).to(torch.bool)
        return self.norm(self.layer(x, src_key_padding_mask=mask)[:, 0])


class SentenceEncoder(nn.Module):
    """Instructions -> (B, dim) sentence embeddings."""

    def __init__(self, config: CLIPortConfig) -> None:
        super().__init__()
        from transformers import CLIPTextConfig, CLIPTextModelWithProjection

        tower, tokenizer = load_text_tower(config, "clip", CLIPTextModelWithProjection,
                                           CLIPTextConfig)
        tower.requires_grad_(config.text_train != "frozen")
        self.text = TextEncoder.for_options(tower, tokenizer, config)
        projection = getattr(tower, "text_projection", None)
        self.is_clip = isinstance(projection, nn.Linear)
        self.pooling = (AttentionPooling(self.text.dim, config.text_max_length)
                        if config.sentence_pooling == "attention" else None)
        native_clip = self.is_clip and self.pooling is None
        self.dim = projection.out_features if native_clip else self.text.dim

    def forward(self, instructions: list[str]) -> torch.Tensor:
        tokens, pads = self.text(list(instructions))
        pads = pads.to(tokens.device)
        if self.pooling is not None:
            return self.pooling(tokens, pads)
        valid = ~pads
        if self.is_clip:
            # the end-of-text token is the last unpadded one (the tokenizer appends it
            # after truncating), where CLIP pools its sentence
            last = valid.sum(1).clamp(min=1) - 1
            pooled = tokens[torch.arange(tokens.shape[0], device=tokens.device), last]
            return self.text.tower.text_projection(pooled)
        weights = valid.to(tokens.dtype)[..., None]
        return (tokens * weights).sum(1) / weights.sum(1).clamp(min=1.0)

    def clear_cache(self) -> None:
        self.text.clear_cache()
