"""The CLIPort network: pick attention and place transport, each from two-stream networks.

    inputs      RGB (uint8) and the height above the table (cm), resized to image_size;
                RGB normalised as CLIP's processor does, for both streams
    semantic    one CLIP vision tower gives the token grid of the whole image (shared by
                the attention and the key network) and of each query crop; one sentence
                embedding per instruction (baselines/cliport/text.py)
    pick        attention: a two-stream network on the whole image -> (B, H, W) logits
    place       transport: the query network on rotated crops around the pick, the key
                network on the whole image, correlated -> (B, A, H, W) logits
                (baselines/cliport/transport.py)

CLIPort keeps a copy of frozen CLIP RN50 in each of its three networks; frozen, the copies
are one function, so one tower serves all three here (and when it trains, as in `small`,
the three share it, and the whole image is encoded once for pick and key). The logits
are computed at image_size and resized (bilinear) to the observation's size, where the
softmax and the one-hot labels live.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from baselines.cliport.config import CLIPortConfig
from baselines.cliport.streams import TwoStream, resize
from baselines.cliport.text import SentenceEncoder
from baselines.cliport.transport import correlate, query_crops
from baselines.common.text import quiet_loading, resolve_source

IN_CHANNELS = 4  # RGB, height
# CLIP's image processor (openai/clip-vit-*): the statistics its towers were trained with
CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)


def load_vision_tower(config: CLIPortConfig) -> nn.Module:
    """CLIP's vision transformer: pretrained from `vision_model` (a full CLIP checkpoint
    gives its vision half), or random from `vision_config`; frozen unless "full"."""
    from transformers import CLIPVisionConfig, CLIPVisionModel

    with quiet_loading():
        if config.vision_model:
            tower = CLIPVisionModel.from_pretrained(resolve_source(config.vision_model))
        else:
            tower = CLIPVisionModel(CLIPVisionConfig(**config.vision_config))
    return tower.requires_grad_(config.vision_train == "full")


class Encoded(NamedTuple):
    """What pick and place share for one batch."""

    rgbd: torch.Tensor  # (B, 4, S, S) the streams' input
    grid: torch.Tensor  # (B, D, g, g) CLIP tokens of the whole image
    sentence: torch.Tensor  # (B, sentence dim)
    size: tuple[int, int]  # the observation's (H, W)


class CLIPortModel(nn.Module):
    """forward(rgb, height, instructions, picks_uv) -> (pick (B, H, W), place (B, A, H, W))
    logits at the input's size; the transport crops around `picks_uv` ((B, 2), pixels of
    the input, e.g. the demonstrated picks in training)."""

    def __init__(self, config: CLIPortConfig) -> None:
        super().__init__()
        self.config = config
        self.vision = load_vision_tower(config)
        self.sentence = SentenceEncoder(config)
        token_dim = int(self.vision.config.hidden_size)
        nets = dict(in_channels=IN_CHANNELS, token_dim=token_dim,
                    sentence_dim=self.sentence.dim, spatial_widths=config.spatial_widths,
                    semantic_widths=config.semantic_widths, lang_stages=config.lang_stages)
        self.attention = TwoStream(**nets, out_channels=1)
        self.key = TwoStream(**nets, out_channels=config.transport_dim)
        self.query = TwoStream(**nets, out_channels=config.transport_dim)
        self.register_buffer("mean", torch.tensor(CLIP_MEAN)[:, None, None], persistent=False)
        self.register_buffer("std", torch.tensor(CLIP_STD)[:, None, None], persistent=False)

    def token_grid(self, rgb: torch.Tensor) -> torch.Tensor:
        """(M, 3, s, s) normalised RGB -> (M, D, g, g) CLIP patch tokens on their grid
        (the position embedding interpolated for any s other than the tower's own)."""
        frozen = self.config.vision_train == "frozen"
        with torch.set_grad_enabled(torch.is_grad_enabled() and not frozen):
            tokens = self.vision(pixel_values=rgb, interpolate_pos_encoding=True
                                 ).last_hidden_state[:, 1:]  # drop the class token
        m, n, d = tokens.shape
        g = math.isqrt(n)
        return tokens.transpose(1, 2).reshape(m, d, g, g)

    def encode(self, rgb: torch.Tensor, height: torch.Tensor,
               instructions: list[str]) -> Encoded:
        """(B, 3, H, W) uint8 RGB, (B, H, W) heights (cm) -> the shared encodings."""
        size = (int(rgb.shape[-2]), int(rgb.shape[-1]))
        s = self.config.image_size
        colour = rgb.float() / 255.0
        depth = height.float()[:, None]
        if size != (s, s):
            colour = F.interpolate(colour, size=(s, s), mode="bilinear", align_corners=False,
                                   antialias=True)
            depth = F.interpolate(depth, size=(s, s), mode="bilinear", align_corners=False,
                                  antialias=True)
        colour = (colour - self.mean) / self.std
        sentence = self.sentence(list(instructions)).to(colour.dtype)
        return Encoded(torch.cat([colour, depth], 1), self.token_grid(colour), sentence, size)

    def pick_logits(self, enc: Encoded) -> torch.Tensor:
        """(B, H, W) attention logits."""
        return resize(self.attention(enc.rgbd, enc.grid, enc.sentence), enc.size)[:, 0]

    def place_logits(self, enc: Encoded, picks_uv: torch.Tensor) -> torch.Tensor:
        """(B, A, H, W) transport logits for picks at `picks_uv` ((B, 2) input pixels)."""
        config = self.config
        b, a = enc.rgbd.shape[0], config.n_rotations
        scale = torch.tensor([config.image_size / enc.size[1], config.image_size / enc.size[0]])
        centres = picks_uv.detach().to("cpu", torch.float64) * scale.to(torch.float64)
        crops = query_crops(enc.rgbd, centres, config.crop_size, a)  # (B * A, 4, K, K)
        sentence = enc.sentence.repeat_interleave(a, 0)
        kernels = self.query(crops, self.token_grid(crops[:, :3]), sentence)
        keys = self.key(enc.rgbd, enc.grid, enc.sentence)
        logits = correlate(keys, kernels.reshape(b, a, *kernels.shape[1:]))
        return resize(logits, enc.size)

    def forward(self, rgb: torch.Tensor, height: torch.Tensor, instructions: list[str],
                picks_uv: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        enc = self.encode(rgb, height, instructions)
        return self.pick_logits(enc), self.place_logits(enc, picks_uv)

