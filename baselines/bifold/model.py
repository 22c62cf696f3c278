"""The BiFold network: towers -> [text, context, current image] tokens -> fusion -> heatmaps.

Sequence given to the fusion transformer, per sample:

    [text class token, text tokens (L), image class token,
     context frame 1 tokens (N), ..., context frame H tokens (N), current frame tokens (N)]

One learned class token per modality marks where each modality's tokens begin; every frame
(context slots and the current one) gets a learned positional embedding (time slot x
patch), so the fusion can tell the time steps apart. Context slots are padded at the
oldest end (baselines/common/data.py), the current frame is always last, and only its N
output tokens go on to the pick and place decoders.

The `paper` preset lays the sequence out as the official code does (bifold/models/
siglip.py `SiglipSequential.forward`, bifold/models/fusion.py `ConcatTransformer`):

    [text class token, text tokens (L),
     image class token, context frame 1 tokens (N), ..., image class token, frame H (N),
     image class token, current frame tokens (N)]

with one (1, H*(N+1), D) positional embedding over the context part, a learned modality
embedding on every token (text 0, image 1), its own fusion block and masking, and no final
LayerNorm (the config's options, baselines/bifold/config.py, name each difference).
"""

from __future__ import annotations

import torch
from torch import nn

from baselines.bifold.config import BiFoldConfig
from baselines.bifold.towers import load_text_tower, load_vision_tower
from baselines.common.decoder import HeatmapDecoder
from baselines.common.fusion import PreNormTransformer, fusion_encoder
from baselines.common.text import TextEncoder, hidden_size


def _project(dim: int, width: int) -> nn.Module:
    return nn.Identity() if dim == width else nn.Linear(dim, width)


class BiFoldModel(nn.Module):
    """forward(rgb, instructions, context_rgb, context_valid) -> (B, 2, H, W) logits
    (pick, place) at the input's resolution; with arms "both" (B, 4, H, W): left pick,
    left place, right pick, right place."""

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
        self.width = width
        self.text_token = nn.Parameter(torch.zeros(1, 1, width))
        self.image_token = nn.Parameter(torch.zeros(1, 1, width))
        self.per_frame_token = config.frame_class_tokens == "every_frame"
        if config.frame_positions == "every_frame":
            pos_shape: tuple[int, ...] = (context_frames + 1, self.patches, width)
        else:  # the context frames' tokens, each frame's class token included
            pos_shape = (1, context_frames * (self.patches + int(self.per_frame_token)),
                         width)
        self.frame_pos = nn.Parameter(torch.zeros(pos_shape)) if pos_shape[1] else None
        for p in (self.text_token, self.image_token, self.frame_pos):
            if p is None:
                continue
            if config.token_init == "randn":
                nn.init.normal_(p)
            else:
                nn.init.trunc_normal_(p, std=0.02)
        self.token_types: nn.Embedding | None = None
        if config.token_types:  # the official init: normal, std 0.02
            self.token_types = nn.Embedding(2, width)
            nn.init.normal_(self.token_types.weight, std=0.02)
        self.fusion: nn.Module = (PreNormTransformer(config, width)
                                  if config.fusion_block == "official"
                                  else fusion_encoder(config, width))
        self.norm = nn.LayerNorm(width) if config.fusion_norm else nn.Identity()
        self.pick = HeatmapDecoder(width, self.patch_size, config.decoder_activation)
        self.place = HeatmapDecoder(width, self.patch_size, config.decoder_activation)
        # arms "both": the left arm's decoders beside the right arm's, which keep their
        # names, so a one-arm model's weights and draws are unchanged
        self.two_arms = config.arms == "both"
        if self.two_arms:
            self.left_pick = HeatmapDecoder(width, self.patch_size, config.decoder_activation)
            self.left_place = HeatmapDecoder(width, self.patch_size,
                                             config.decoder_activation)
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
        out = torch.zeros(b, h, self.patches, self.width, device=context_rgb.device)
        # padded slots stay visible as keys under the official query mask: encode them
        skip = self.skip_padded_frames and self.config.context_mask == "keys"
        chosen = context_valid if skip else torch.ones_like(context_valid)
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
        device = rgb.device
        current = self.encode_images(self.pixels(rgb))
        if self.config.frame_positions == "every_frame":
            current = current + self.frame_pos[h]
        text, text_pads = self.text(list(instructions))
        text = self.text_proj(text.to(current.dtype))
        image_token = self.image_token.expand(b, -1, -1)
        # per token: a pad the fusion hides as a key, a padded slot's query row, modality
        keys = [torch.zeros(b, 1, dtype=torch.bool, device=device),
                text_pads.to(device) if self.config.mask_text_padding
                else torch.zeros(b, text.shape[1], dtype=torch.bool, device=device)]
        parts = [self.text_token.expand(b, -1, -1), text]
        if not self.per_frame_token:
            parts.append(image_token)
            keys.append(torch.zeros(b, 1, dtype=torch.bool, device=device))
        text_length = 1 + text.shape[1]
        padded = torch.zeros(b, 0, dtype=torch.bool, device=device)
        if h:
            if context_rgb is None or context_valid is None:
                raise ValueError(f"this model takes {h} context frames (context_rgb and "
                                 "context_valid)")
            context_valid = context_valid.to(torch.bool)
            ctx = self._context_tokens(context_rgb, context_valid)
            if self.config.frame_positions == "every_frame":
                ctx = ctx + self.frame_pos[:h]
            if self.per_frame_token:
                ctx = torch.cat([image_token[:, None].expand(b, h, 1, -1).to(ctx.dtype), ctx],
                                2)
            ctx = ctx.reshape(b, -1, ctx.shape[-1])
            if self.config.frame_positions == "context":
                ctx = ctx + self.frame_pos
            parts.append(ctx)
            padded = (~context_valid)[:, :, None].expand(b, h, ctx.shape[1] // h).reshape(b, -1)
            keys.append(padded)
        if self.per_frame_token:
            current = torch.cat([image_token.to(current.dtype), current], 1)
        parts.append(current)
        keys.append(torch.zeros(b, current.shape[1], dtype=torch.bool, device=device))
        tokens = torch.cat(parts, 1)
        if self.token_types is not None:
            kinds = torch.ones(tokens.shape[1], dtype=torch.long, device=device)
            kinds[:text_length] = 0
            tokens = tokens + self.token_types(kinds)
        fused = self._fuse(tokens, torch.cat(keys, 1), padded, text_length)
        tokens = self.norm(fused[:, -self.patches:])
        maps = [self.pick(tokens, size), self.place(tokens, size)]
        if self.two_arms:  # left pick, left place, right pick, right place
            maps = [self.left_pick(tokens, size), self.left_place(tokens, size), *maps]
        return torch.stack(maps, 1)

    def _fuse(self, tokens: torch.Tensor, pads: torch.Tensor, padded: torch.Tensor,
              text_length: int) -> torch.Tensor:
        """The fusion transformer under the configured mask. "keys" hides the empty
        context slots as KEYS (src_key_padding_mask): no token attends to them, so their
        content cannot reach the current frame's tokens. "queries" is the official code's
        mask (bifold/models/transformer.py `Attention.forward`): it masks the padded
        slots' query ROWS, which leaves them visible as keys to every other token; that is
        not what the paper describes, and context_mask "keys" fixes it."""
        if self.config.context_mask == "keys":
            if self.config.fusion_block == "official":
                return self.fusion(tokens, key_padding_mask=pads)
            return self.fusion(tokens, src_key_padding_mask=pads)
        queries = torch.zeros_like(pads)
        if padded.shape[1]:
            queries[:, text_length:text_length + padded.shape[1]] = padded
        context = slice(text_length, text_length + padded.shape[1])
        keys = pads.clone()
        keys[:, context] = False  # padded slots: masked as queries only
        return self.fusion(tokens, key_padding_mask=keys if bool(keys.any()) else None,
                           query_mask=queries if bool(queries.any()) else None)


def count_parameters(model: nn.Module) -> tuple[int, int]:
    """(trainable, total) parameter counts."""
    total = sum(p.numel() for p in model.parameters())
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    return trainable, total

