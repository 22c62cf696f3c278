"""The official CLIPort agent's computation (`architecture: "official"`, the `paper`
preset): `TwoStreamClipLingUNetLatTransporterAgent` of cliport/agents/transporter_lang_goal.py
with the networks of baselines/cliport/lingunet.py, batched.

    input      raw colour (0..255) and three copies of the height above the table in
               metres (the official 6-channel `get_image`), at image_size
    sentence   CLIP RN50's own: the end-of-text feature through its text projection,
               frozen (`encode_text_with_embeddings`; the tokenizer is `text_tokenizer`)
    pick       the attention on the image zero-padded to a square (`Attention.padding`),
               one rotation, cropped back
    place      the transport (cliport/models/core/transport.py): the image zero-padded by
               crop_size / 2 on every side; per rotation the whole padded image turned
               about the pick's pixel (kornia 0.4.1's `warp_affine`, re-expressed with
               torch below) and the crop_size window around it cut out; the query network
               on the crops, the key network on the padded image, their correlation with
               padding crop_size / 2 (one row and column more than the padded image, for
               the even crop), bilinearly resized to the padded size, the padding cut off

The logits come back at the observation's size (the softmax and the one-hot labels live
there), as `CLIPortModel`'s do. Each of the three networks holds its own frozen copy of
CLIP's visual half, as the official code does (their BatchNorm statistics drift apart in
training: `clip_batchnorm`); the text half is one tower, frozen and without normalisation
statistics, so its copies would be one function.
"""

from __future__ import annotations

import copy
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from baselines.cliport.clip_rn50 import build_clip, half_weights
from baselines.cliport.config import CLIPortConfig
from baselines.cliport.lingunet import TwoStreamAttention, TwoStreamTransport
from baselines.cliport.transport import rotation_angles

CM_PER_M = 100.0


class Encoded(NamedTuple):
    raw: torch.Tensor  # (B, 6, S, S) colour 0..255 and three height channels in metres
    sentence: torch.Tensor  # (B, E)
    size: tuple[int, int]  # the observation's (H, W)


def rotate_about(images: torch.Tensor, angles_deg: list[float], pivot_xy: tuple[float, float]
                 ) -> torch.Tensor:
    """(C, H, W) image -> (A, C, H, W), turned by each angle (counter-clockwise as displayed)
    about a pixel (x = column, y = row, pixel centres at integers), as the official
    `ImageRotator` does with kornia 0.4.1: OpenCV's rotation matrix in pixels, normalised
    with the corners-aligned convention (2 / (size - 1)), then `affine_grid` and bilinear
    `grid_sample` with zeros outside and align_corners=False (its default there)."""
    c, h, w = images.shape
    a = torch.tensor(angles_deg, dtype=torch.float64) * torch.pi / 180
    cos, sin = torch.cos(a), torch.sin(a)
    x, y = pivot_xy
    m = torch.zeros(len(angles_deg), 3, 3, dtype=torch.float64)
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2] = cos, sin, (1 - cos) * x - sin * y
    m[:, 1, 0], m[:, 1, 1], m[:, 1, 2] = -sin, cos, sin * x + (1 - cos) * y
    m[:, 2, 2] = 1
    n = torch.tensor([[2 / (w - 1), 0, -1], [0, 2 / (h - 1), -1], [0, 0, 1]],
                     dtype=torch.float64)
    theta = torch.linalg.inv(n @ m @ torch.linalg.inv(n))[:, :2]
    grid = F.affine_grid(theta.to(images.dtype).to(images.device),
                         [len(angles_deg), c, h, w], align_corners=False)
    return F.grid_sample(images.expand(len(angles_deg), c, h, w), grid, mode="bilinear",
                         padding_mode="zeros", align_corners=False)


class SentenceTower(nn.Module):
    """Instructions -> (B, E) CLIP sentences from the frozen text half."""

    def __init__(self, tower: nn.Module, tokenizer_source: str, max_length: int) -> None:
        super().__init__()
        from transformers import AutoTokenizer

        from baselines.common.text import quiet_loading, resolve_source

        self.text = tower.requires_grad_(False)
        with quiet_loading():
            self.tokenizer = AutoTokenizer.from_pretrained(resolve_source(tokenizer_source))
        self.max_length = max_length

    def forward(self, instructions: list[str]) -> torch.Tensor:
        batch = self.tokenizer(list(instructions), padding=True, truncation=True,
                               max_length=self.max_length, return_tensors="pt")
        device = self.text.positional_embedding.device
        with torch.no_grad():
            return self.text(batch["input_ids"].to(device),
                             batch["attention_mask"].sum(1).to(device)).float()


class PaperCLIPortModel(nn.Module):
    """The interface of `CLIPortModel` (encode, pick_logits, place_logits, forward) over
    the official networks. clip_weights False skips reading vision_model's file, for a
    checkpoint that brings every weight (the tokenizer is still `text_tokenizer`)."""

    def __init__(self, config: CLIPortConfig, clip_weights: bool = True) -> None:
        super().__init__()
        self.config = config
        visual, text = build_clip(config.vision_model if clip_weights else "",
                                  config.clip_config)
        visual.eval()
        copies = [visual, copy.deepcopy(visual), copy.deepcopy(visual)]
        self.text = SentenceTower(text, config.text_tokenizer or config.vision_model,
                                  config.text_max_length)
        dim = text.text_projection.shape[1]
        self.attention = TwoStreamAttention(copies[0], config.clip_batchnorm, dim)
        self.transport = TwoStreamTransport((copies[1], copies[2]), config.clip_batchnorm,
                                            dim, config.transport_dim)
        self._half = False

    def clip_halves(self) -> list[nn.Module]:
        return [self.text.text, self.attention.attn_stream_two.clip_rn50.visual,
                self.transport.key_stream_two.clip_rn50.visual,
                self.transport.query_stream_two.clip_rn50.visual]

    def _precision(self, device: torch.device) -> None:
        """CLIP in half precision on a GPU (`clip_precision: float16`), as OpenAI's
        `build_model` leaves it; on the CPU it stays float32, where half convolutions are
        slow or missing."""
        if self.config.clip_precision == "float16" and device.type == "cuda" and not self._half:
            for module in self.clip_halves():
                half_weights(module)
            self._half = True

    def encode(self, rgb: torch.Tensor, height: torch.Tensor,
               instructions: list[str]) -> Encoded:
        """(B, 3, H, W) uint8 RGB, (B, H, W) heights (cm) -> the shared encodings."""
        self._precision(rgb.device)
        size = (int(rgb.shape[-2]), int(rgb.shape[-1]))
        s = self.config.image_size
        colour = rgb.float()
        depth = (height.float() / CM_PER_M)[:, None]
        if size != (s, s):
            colour = F.interpolate(colour, size=(s, s), mode="bilinear", align_corners=False,
                                   antialias=True)
            depth = F.interpolate(depth, size=(s, s), mode="bilinear", align_corners=False,
                                  antialias=True)
        raw = torch.cat([colour, depth, depth, depth], 1)
        return Encoded(raw, self.text(list(instructions)), size)

    def pick_logits(self, enc: Encoded) -> torch.Tensor:
        """(B, H, W) attention logits: the image padded to a square, then cropped back."""
        h, w = enc.raw.shape[-2:]
        side = max(h, w)
        top, left = (side - h) // 2, (side - w) // 2
        padded = F.pad(enc.raw, [left, side - w - left, top, side - h - top])
        logits = self.attention(padded, enc.sentence)[:, :, top:top + h, left:left + w]
        return resize(logits, enc.size)[:, 0]

    def place_logits(self, enc: Encoded, picks_uv: torch.Tensor) -> torch.Tensor:
        """(B, A, H, W) transport logits for picks at `picks_uv` ((B, 2) input pixels)."""
        config = self.config
        b, a, half = enc.raw.shape[0], config.n_rotations, config.crop_size // 2
        s_h, s_w = enc.raw.shape[-2:]
        padded = F.pad(enc.raw, [half] * 4)
        uv = picks_uv.detach().to("cpu", torch.float64)
        cols = (uv[:, 0] * s_w / enc.size[1]).floor().long().clamp(0, s_w - 1)
        rows = (uv[:, 1] * s_h / enc.size[0]).floor().long().clamp(0, s_h - 1)
        angles = rotation_angles(a)
        crops = []
        for i in range(b):
            r, c = int(rows[i]) + half, int(cols[i]) + half
            turned = rotate_about(padded[i], angles, (float(c), float(r)))
            crops.append(turned[:, :, r - half:r + half, c - half:c + half])
        kernels = self.transport.query(torch.cat(crops), enc.sentence.repeat_interleave(a, 0))
        keys = self.transport.key(padded, enc.sentence)
        k, p_h, p_w = keys.shape[1:]
        out = F.conv2d(keys.reshape(1, b * k, p_h, p_w), kernels, padding=half, groups=b)
        out = F.interpolate(out.reshape(b, a, *out.shape[-2:]), size=(p_h, p_w),
                            mode="bilinear", align_corners=False)
        return resize(out[:, :, half:p_h - half, half:p_w - half], enc.size)

    def forward(self, rgb: torch.Tensor, height: torch.Tensor, instructions: list[str],
                picks_uv: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        enc = self.encode(rgb, height, instructions)
        return self.pick_logits(enc), self.place_logits(enc, picks_uv)


def resize(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False)
