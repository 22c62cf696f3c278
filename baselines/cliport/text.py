"""The sentence embedding CLIPort multiplies into its decoder: one vector per instruction.

CLIPort took CLIP's sentence embedding (the end-of-text token's feature through CLIP's text
projection). Here a CLIP text tower is loaded as `CLIPTextModelWithProjection` (from a
full CLIP checkpoint it reads the text half and the projection), and its sentence is the
last unpadded token, the end-of-text token, through `text_projection`; any other encoder
(the bundled MiniLM of `small`, a BERT) gives the mean of its unpadded tokens, its own
sentence embedding. Loading and the per-instruction cache of a frozen tower are the shared
ones (baselines/common/text.py).
"""

from __future__ import annotations

import torch
from torch import nn

from baselines.cliport.config import CLIPortConfig
from baselines.common.text import TextEncoder, load_text_tower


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
        self.dim = projection.out_features if self.is_clip else self.text.dim

    def forward(self, instructions: list[str]) -> torch.Tensor:
        tokens, pads = self.text(list(instructions))
        valid = ~pads.to(tokens.device)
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
