"""Weights files laid out the way the BiFold official code saves them, for the tests of
the converter (baselines/bifold/official.py) and of `harness eval --checkpoint FILE.pth`.

The names come from reading the official code (bifold/models/siglip.py `SiglipSequential`,
fusion.py `ConcatTransformer`, transformer.py `Transformer`, modules.py `ConvDecoder`,
bifold/__main__.py `Trainer.save_model`); the towers' names come from the libraries it
builds them with: transformers' joint `SiglipModel` inside peft's `LoraModel` with the
adapter "siglip_adapter". The architecture is the config's, so a reduced one
(`official_config`) writes a file of a few megabytes.

    config = official_config()
    state = write_official_checkpoint(tmp_path / "last.pth", config)
    policy = BiFoldMethod().load_official(tmp_path / "last.pth", asdict(config), seed=0)
"""

from __future__ import annotations

import random
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from baselines.bifold.config import MINILM, PRESETS, BiFoldConfig

# SigLIP towers of the official shape, small: one width for both (the official model
# asserts it), the default 32,000-token vocabulary (the bundled MiniLM tokenizer's ids
# fit it), the vision tower's attention-pooling head kept (SigLIP's default)
OFFICIAL_TEXT = {"hidden_size": 32, "num_hidden_layers": 1, "num_attention_heads": 2,
                 "intermediate_size": 64}
OFFICIAL_VISION = {**OFFICIAL_TEXT, "image_size": 64, "patch_size": 16}


def official_config(**changes) -> BiFoldConfig:
    """The `paper` preset (every official-behaviour option) on reduced towers and a
    two-layer fusion, built offline, then `changes`."""
    base = replace(PRESETS["paper"], vision_model="", vision_config=OFFICIAL_VISION,
                   text_model="", text_config=OFFICIAL_TEXT, text_tokenizer=MINILM,
                   fusion_layers=2, fusion_heads=2)
    return replace(base, **changes)


def _tower_state(config: BiFoldConfig) -> dict[str, torch.Tensor]:
    from peft import LoraConfig, LoraModel
    from transformers import SiglipConfig, SiglipModel

    joint = SiglipModel(SiglipConfig(text_config=dict(config.text_config),
                                     vision_config=dict(config.vision_config)))
    lora = LoraConfig(r=config.lora_rank, lora_alpha=config.lora_alpha,
                      lora_dropout=config.lora_dropout, target_modules=["q_proj", "v_proj"])
    wrapped = LoraModel(joint, lora, "siglip_adapter")
    return {f"siglip_model.{k}": v for k, v in wrapped.state_dict().items()}


def official_shapes(config: BiFoldConfig, context_frames: int = 3
                    ) -> dict[str, tuple[int, ...]]:
    """{official name: shape} of BiFold's own layers (the towers aside), single-arm."""
    width = int(config.vision_config.get("hidden_size", 768))
    image = int(config.vision_config.get("image_size", 224))
    patch = int(config.vision_config.get("patch_size", 16))
    patches, hidden = (image // patch) ** 2, int(width * config.mlp_ratio)
    shapes: dict[str, tuple[int, ...]] = {"text_token": (1, 1, width),
                                          "image_token": (1, 1, width)}
    if context_frames:
        shapes["context_pos_embedding"] = (1, context_frames * (patches + 1), width)
    fusion = "pick_place.fusion"
    shapes[f"{fusion}.token_type_embeddings.weight"] = (2, width)
    for i in range(config.fusion_layers):
        layer = f"{fusion}.transformer_encoder.layers.{i}"
        shapes |= {f"{layer}.0.norm.weight": (width,), f"{layer}.0.norm.bias": (width,),
                   f"{layer}.0.fn.to_qkv.weight": (3 * width, width),
                   f"{layer}.0.fn.to_out.0.weight": (width, width),
                   f"{layer}.0.fn.to_out.0.bias": (width,),
                   f"{layer}.1.norm.weight": (width,), f"{layer}.1.norm.bias": (width,),
                   f"{layer}.1.fn.net.0.weight": (hidden, width),
                   f"{layer}.1.fn.net.0.bias": (hidden,),
                   f"{layer}.1.fn.net.3.weight": (width, hidden),
                   f"{layer}.1.fn.net.3.bias": (width,)}
    # ConvDecoder: width -> width/2 -> width/2 -> width/4 -> width/4 -> 1, 1x1 kernels,
    # an Upsample after each but the last (the odd indices of decoder_net)
    channels = [width, width // 2, width // 2, width // 4, width // 4, 1]
    for head in ("pick", "place"):
        for k in range(5):
            net = f"pick_place.{head}_decoder.decoder_net.{2 * k}"
            shapes[f"{net}.weight"] = (channels[k + 1], channels[k], 1, 1)
            shapes[f"{net}.bias"] = (channels[k + 1],)
    return shapes


def official_state_dict(config: BiFoldConfig, context_frames: int = 3, seed: int = 0
                        ) -> dict[str, torch.Tensor]:
    """A state dict under the official names and shapes, every tensor random (distinct
    values, so a test can tell where each one landed)."""
    torch.manual_seed(seed)
    state = _tower_state(config)
    g = torch.Generator().manual_seed(seed)
    for name, shape in official_shapes(config, context_frames).items():
        state[name] = torch.randn(shape, generator=g) * 0.05
    for name in state:  # the LoRA B matrices start at zero: make them count
        if ".lora_B." in name:
            state[name] = torch.randn(state[name].shape, generator=g) * 0.05
    return state


def write_official_checkpoint(path: str | Path, config: BiFoldConfig,
                              context_frames: int = 3, seed: int = 0
                              ) -> dict[str, torch.Tensor]:
    """Write `path` as `Trainer.save_model` does (the weights under "model", beside the
    epoch, the random states and the optimiser's) and return the weights."""
    state = official_state_dict(config, context_frames, seed)
    torch.save({"epoch": config.epochs,
                "random_states": (random.getstate(), np.random.get_state(),
                                  torch.get_rng_state(), None),
                "model": state, "optimizer": {"state": {}, "param_groups": []}}, path)
    return state
