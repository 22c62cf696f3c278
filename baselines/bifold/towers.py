"""The image and text encoders: loaded by Hugging Face id or local directory, or built
from a SigLIP config with random weights; LoRA. The text tower's loading and its
per-instruction cache are the shared ones (baselines/common/text.py).

Both towers give their last hidden states as tokens (the paper's choice: SigLIP's pooled
embedding is a contrastive summary, the tokens keep where things are).
"""

from __future__ import annotations

import warnings
from typing import Any

from torch import nn

from baselines.bifold.config import BiFoldConfig
from baselines.common.text import load_text_tower as load_shared_text_tower
from baselines.common.text import quiet_loading, resolve_source

# attention projections LoRA adapts, by architecture (the paper: SigLIP's q_proj, v_proj)
LORA_TARGETS = {"siglip": ["q_proj", "v_proj"], "siglip_vision_model": ["q_proj", "v_proj"],
                "siglip_text_model": ["q_proj", "v_proj"], "bert": ["query", "value"]}


def load_vision_tower(config: BiFoldConfig) -> nn.Module:
    """SigLIP's vision transformer: pretrained from `vision_model`, or random from
    `vision_config`."""
    from transformers import SiglipVisionConfig, SiglipVisionModel

    with quiet_loading():
        if config.vision_model:
            tower = SiglipVisionModel.from_pretrained(resolve_source(config.vision_model))
        else:
            tower = SiglipVisionModel(SiglipVisionConfig(**config.vision_config))
    return _adapt(tower, config.vision_train, config, pretrained=bool(config.vision_model))


def load_text_tower(config: BiFoldConfig) -> tuple[nn.Module, Any]:
    """(text encoder, tokenizer). A SigLIP checkpoint gives its text transformer; any
    other model (the bundled MiniLM, a BERT) is loaded with AutoModel."""
    from transformers import SiglipTextConfig, SiglipTextModel

    tower, tokenizer = load_shared_text_tower(config, "siglip", SiglipTextModel,
                                              SiglipTextConfig)
    # text_model "" is the random tower (the bundled MiniLM's name resolves to a directory)
    pretrained = bool(config.text_model)
    return _adapt(tower, config.text_train, config, pretrained=pretrained), tokenizer


def _adapt(tower: nn.Module, mode: str, config: BiFoldConfig, pretrained: bool) -> nn.Module:
    """Apply the training mode: LoRA adapters (base weights frozen), full, or frozen."""
    if mode == "lora":
        if not pretrained:
            # LoRA keeps the base weights and learns a low-rank change of them: on random
            # weights that freezes a random network. Only the GPU benchmark's from-scratch
            # stand-in for SigLIP base does it, to time the paper's computation.
            warnings.warn("LoRA on a randomly initialised tower: its base weights stay "
                          "random (use 'full' to train it)", stacklevel=3)
        from peft import LoraConfig, inject_adapter_in_model

        targets = LORA_TARGETS.get(tower.config.model_type, ["q_proj", "v_proj"])
        lora = LoraConfig(r=config.lora_rank, lora_alpha=config.lora_alpha,
                          lora_dropout=config.lora_dropout, target_modules=targets)
        tower = inject_adapter_in_model(lora, tower)
        for name, parameter in tower.named_parameters():
            parameter.requires_grad = "lora_" in name
    else:
        tower.requires_grad_(mode == "full")
    return tower
