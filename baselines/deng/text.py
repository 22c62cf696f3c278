"""The text tower: CLIP's text encoder by Hugging Face id or local directory (`paper`), the
bundled offline MiniLM (`small`), or a random CLIP text tower from a config (tests).

Per-token last hidden states become the text tokens, as Deng et al. took CLIP's per-token
embeddings. Loading, and the wrapper that tokenises, masks and caches a frozen tower's
outputs per instruction, are the shared ones (baselines/common/text.py); this module only
picks CLIP's architecture and applies the train mode (frozen or full, no LoRA).
"""

from __future__ import annotations

from baselines.common.text import TextEncoder, load_text_tower
from baselines.deng.config import DengConfig


def load_text_encoder(config: DengConfig) -> TextEncoder:
    """The tower named by `config.text_model`, wrapped: frozen (and cached) or trained."""
    from transformers import CLIPTextConfig, CLIPTextModel

    tower, tokenizer = load_text_tower(config, "clip", CLIPTextModel, CLIPTextConfig)
    tower.requires_grad_(config.text_train != "frozen")
    return TextEncoder.for_options(tower, tokenizer, config)
