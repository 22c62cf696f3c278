"""The BiFold network: towers -> [text, context, current image] tokens -> fusion -> heatmaps.

Sequence given to the fusion transformer, per sample:

    [text class token, text tokens (L), image class token,
     context frame 1 tokens (N), ..., context frame H tokens (N), current frame tokens (N)]

One learned class token per modality marks where each modality's tokens begin; every frame
(context slots and the current one) gets a learned positional embedding (time slot x
patch), so the fusion can tell the time steps apart. Context slots are padded at the
oldest end (baselines/common/data.py), the current frame is always last, and only its N
output tokens go on to the pick and place decoders.
"""

from __future__ import annotations

import torch
from torch import nn

from baselines.bifold.config import BiFoldConfig
from baselines.bifold.towers import load_text_tower, load_vision_tower
from baselines.common.decoder import HeatmapDecoder
from baselines.common.fusion import fusion_encoder
from baselines.common.text import TextEncoder, hidden_size


def _project(dim: int, width: int) -> nn.Module:
    return nn.Identity() if dim == width else nn.Linear(dim, width)


class BiFoldModel(nn.Module):
    """forward(rgb, instructions, context_rgb, context_valid) -> (B, 2, H, W) logits
    (pick, place) at the input's resolution."""

    def __init__(self, config: BiFoldConfig, context_frames: int) -> None:
        super().__init__()
        self.config = config
        self.context_frames = context_frames
        self.vision = load_vision_tower(config)
        tower, tokenizer = load_text_tower(config)
        self.text = TextEncoder.for_options(tower, tokenizer, config)
        vcfg = self.vision.config
        self.image_size = int(vcfg.image_size)
        self.patch_size = int(vcfg.patch_size)
        self.patches = (self.image_size // self.patch_size) ** 2
        width = config.fusion_dim or hidden_size(self.vision)
        self.vision_proj = _project(hidden_size(self.vision), width)
        self.text_proj = _project(self.text.dim, width)
        self.text_token = nn.Parameter(torch.zeros(1, 1, width))
        self.image_token = nn.Parameter(torch.zeros(1, 1, width))
        self.frame_pos = nn.Parameter(torch.zeros(context_frames + 1, self.patches, width))
        for p in (self.text_token, self.image_token, self.frame_pos):
            nn.init.trunc_normal_(p, std=0.02)
        self.fusion = fusion_encoder(config, width)
        self.norm = nn.LayerNorm(width)
        self.pick = HeatmapDecoder(width, self.patch_size)
        self.place = HeatmapDecoder(width, self.patch_size)
        # Encode only the filled context slots: the padded ones are masked out of the
        # fusion anyway, so skipping them changes nothing but the cost (the tests switch
        # it off to check that the mask alone hides them).
        self.skip_padded_frames = True

    def pixels(self, rgb: torch.Tensor) -> torch.Tensor:
        """(..., 3, H, W) uint8 -> SigLIP's input: the model's size, scaled to [-1, 1]
        (SigLIP's processor: mean 0.5, std 0.5)."""
        shape = rgb.shape
        x = rgb.reshape(-1, *shape[-3:]).float() / 127.5 - 1.0
        if tuple(x.shape[-2:]) != (self.image_size, self.image_size):
            x = nn.functional.interpolate(x, size=(self.image_size, self.image_size),
                                          mode="bilinear", align_corners=False,
                                          antialias=True)
        return x

    def encode_images(self, pixels: torch.Tensor) -> torch.Tensor:
        """(M, 3, S, S) -> (M, N, width) projected last hidden states."""
        return self.vision_proj(self.vision(pixel_values=pixels).last_hidden_state)

    def _context_tokens(self, context_rgb: torch.Tensor,
                        context_valid: torch.Tensor) -> torch.Tensor:
        """(B, H, N, width) tokens of the context slots (zeros where not encoded)."""
        b, h = context_valid.shape
        width = self.frame_pos.shape[-1]
        out = torch.zeros(b, h, self.patches, width, device=context_rgb.device)
        chosen = context_valid if self.skip_padded_frames else torch.ones_like(context_valid)
        if not bool(chosen.any()):
            return out
        pixels = self.pixels(context_rgb[chosen])
        if self.config.context_grad:
            tokens = self.encode_images(pixels)
        else:
            # CPU-forced (the `small` preset): the context frames go through the same
            # tower without gradient; the current frame alone trains it. On 2 cores the
            # backward pass through three more frames is most of a step's cost.
            with torch.no_grad():
                tokens = self.encode_images(pixels)
        out = out.to(tokens.dtype)
        out[chosen] = tokens
        return out

    def forward(self, rgb: torch.Tensor, instructions: list[str],
                context_rgb: torch.Tensor | None = None,
                context_valid: torch.Tensor | None = None) -> torch.Tensor:
        b = rgb.shape[0]
        size = (int(rgb.shape[-2]), int(rgb.shape[-1]))
        h = self.context_frames
        current = self.encode_images(self.pixels(rgb)) + self.frame_pos[h]
        text, text_pads = self.text(list(instructions))
        text = self.text_proj(text.to(current.dtype))
        parts = [self.text_token.expand(b, -1, -1), text, self.image_token.expand(b, -1, -1)]
        # True = a key no query may attend to
        pads = [torch.zeros(b, 1, dtype=torch.bool, device=rgb.device), text_pads.to(rgb.device),
                torch.zeros(b, 1, dtype=torch.bool, device=rgb.device)]
        if h:
            if context_rgb is None or context_valid is None:
                raise ValueError(f"this model takes {h} context frames (context_rgb and "
                                 "context_valid)")
            context_valid = context_valid.to(torch.bool)
            ctx = self._context_tokens(context_rgb, context_valid) + self.frame_pos[:h]
            parts.append(ctx.reshape(b, h * self.patches, -1))
            pads.append((~context_valid)[:, :, None].expand(b, h, self.patches)
                        .reshape(b, h * self.patches))
        parts.append(current)
        pads.append(torch.zeros(b, self.patches, dtype=torch.bool, device=rgb.device))
        # The mask hides empty context slots as KEYS (src_key_padding_mask): no token
        # attends to them, so their content cannot reach the current frame's tokens. The
        # official BiFold code masks the padded slots' query rows instead, which leaves
        # them visible as keys to every other token; that is not what the paper describes.
        fused = self.fusion(torch.cat(parts, 1), src_key_padding_mask=torch.cat(pads, 1))
        tokens = self.norm(fused[:, -self.patches:])
        return torch.stack([self.pick(tokens, size), self.place(tokens, size)], 1)


def count_parameters(model: nn.Module) -> tuple[int, int]:
    """(trainable, total) parameter counts."""
    total = sum(p.numel() for p in model.parameters())
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    return trainable, total

