"""The text tower: CLIP's text encoder by Hugging Face id or local directory (`paper`), the
bundled offline MiniLM (`small`), or a random CLIP text tower from a config (tests).

Per-token last hidden states become the text tokens, as Deng et al. took CLIP's per-token
embeddings (their Model/CLIP/model.py `encode_text_with_embeddings`: the states after
`ln_final`, no projection). Loading, and the wrapper that tokenises, masks and caches a
frozen tower's outputs per instruction, are the shared ones (baselines/common/text.py);
this module picks CLIP's architecture, applies the train mode (frozen or full, no LoRA)
and, for `paper`, the official code's way of feeding the tokens (`ClipZerosText`).
"""

from __future__ import annotations

import contextlib

import torch

from baselines.common.text import TextEncoder, load_text_tower
from baselines.deng.config import DengConfig


class ClipZerosText(TextEncoder):
    """The official text input (text_padding "clip_zeros"): every instruction padded to
    the full length with id 0, as OpenAI's `clip.tokenize` pads, the tower run without
    a padding mask (its causal mask keeps the pads from reaching the words), and no pad
    reported, so that the fusion attends all the token states. With `half` the tower's
    arithmetic on a GPU is float16 (text_dtype "float16": `clip.load` leaves CLIP's
    weights in half precision on a GPU), its layer norms float32 as CLIP's are."""

    def __init__(self, *args, half: bool = False, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.half = half

    def _precision(self, device: torch.device) -> contextlib.AbstractContextManager:
        if self.half and device.type == "cuda":
            return torch.autocast("cuda", dtype=torch.float16)
        return contextlib.nullcontext()

    def _encode(self, instructions: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        device = next(self.tower.parameters()).device
        batch = self.tokenizer(instructions, padding="max_length", truncation=True,
                               max_length=self.max_length, return_tensors="pt")
        ids = batch["input_ids"].masked_fill(batch["attention_mask"] == 0, 0).to(device)
        with self._precision(device):
            tokens = self.tower(input_ids=ids).last_hidden_state
        return tokens, torch.zeros(ids.shape, dtype=torch.bool, device=device)


class HalfText(ClipZerosText):
    """The shared masked input, the tower in float16 on a GPU (text_dtype "float16" with
    text_padding "masked")."""

    def _encode(self, instructions: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        device = next(self.tower.parameters()).device
        with self._precision(device):
            return TextEncoder._encode(self, instructions)


def load_text_encoder(config: DengConfig) -> TextEncoder:
    """The tower named by `config.text_model`, wrapped: frozen (and cached) or trained,
    its tokens fed as `text_padding` and `text_dtype` say."""
    from transformers import CLIPTextConfig, CLIPTextModel

    tower, tokenizer = load_text_tower(config, "clip", CLIPTextModel, CLIPTextConfig)
    tower.requires_grad_(config.text_train != "frozen")
    half = config.text_dtype == "float16"
    if config.text_padding == "masked" and not half:
        return TextEncoder.for_options(tower, tokenizer, config)
    wrapper = ClipZerosText if config.text_padding == "clip_zeros" else HalfText
    return wrapper(tower, tokenizer, config.text_max_length,
                   frozen=config.text_train == "frozen", half=half)
