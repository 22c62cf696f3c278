"""The official CLIPort's networks (`architecture: "official"`), module by module under its
module names, so that a checkpoint of its code loads by name (baselines/cliport/official.py).

    spatial    `ResNet45_10s` (cliport/models/resnet_lat.py): RGB-D through bottleneck
               blocks, four stride-2 stages down, five bilinear x2 stages up (the output
               is at twice the input's resolution, then resized to it), the map before
               each decoder stage kept as a lateral
    semantic   `CLIPLingUNetLat` (cliport/models/clip_lingunet_lat.py): CLIP RN50's last
               map, three U-Net stages on RN50's own maps, each first multiplied by a
               projection of the sentence; every stage concatenated with a lateral, ReLU,
               1x1 convolution (`FusionConvLat`); three more up-stages
    two-stream the attention adds the two streams' maps; the transport's key and query
               join them by ReLU and a 1x1 convolution (`trans_stream_fusion_type: conv`)

Every width is a multiple of `w`, CLIP's stem width (64 in RN50, where the widths are the
official ones); a smaller CLIP gives the same network, narrower (the tests). No
normalisation layers (`batchnorm: False`) except the two in each U-Net stage, which the
official code keeps (its `DoubleConv`). The inputs are the official ones: raw colour in
0..255 and three copies of the height in metres; each stream normalises them itself
(`utils.preprocess`: the Transporter's statistics for the spatial stream, CLIP's for the
semantic one).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from baselines.cliport.clip_rn50 import ModifiedResNet

# cliport/utils/utils.py `preprocess`: the Ravens data's colour and height statistics
# ("transporter") and CLIP's image statistics ("clip"); heights in metres
TRANSPORTER_COLOUR = (0.18877631, 0.07276466)
TRANSPORTER_DEPTH = (0.00509261, 0.00903967)
CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)


def transporter_normalise(x: torch.Tensor) -> torch.Tensor:
    """(B, 6, H, W) raw RGB + heights -> the spatial stream's input."""
    colour = (x[:, :3] / 255 - TRANSPORTER_COLOUR[0]) / TRANSPORTER_COLOUR[1]
    depth = (x[:, 3:] - TRANSPORTER_DEPTH[0]) / TRANSPORTER_DEPTH[1]
    return torch.cat([colour, depth], 1)


def clip_normalise(x: torch.Tensor) -> torch.Tensor:
    """(B, 6, H, W) raw input -> (B, 3, H, W) RGB normalised as CLIP's images were."""
    mean = x.new_tensor(CLIP_MEAN)[:, None, None]
    std = x.new_tensor(CLIP_STD)[:, None, None]
    return (x[:, :3] / 255 - mean) / std


class Bottleneck(nn.Module):
    """1x1, kxk, 1x1 convolutions without bias (their normalisation slots empty); the
    shortcut is the input (`IdentityBlock`) or a strided 1x1 projection (`ConvBlock`)."""

    def __init__(self, inputs: int, filters: tuple[int, int, int], stride: int = 1,
                 final_relu: bool = True, project: bool = True) -> None:
        super().__init__()
        f1, f2, f3 = filters
        self.final_relu = final_relu
        self.conv1 = nn.Conv2d(inputs, f1, 1, bias=False)
        self.conv2 = nn.Conv2d(f1, f2, 3, stride=stride, padding=1, bias=False)
        self.conv3 = nn.Conv2d(f2, f3, 1, bias=False)
        if project:
            self.shortcut = nn.Sequential(nn.Conv2d(inputs, f3, 1, stride=stride, bias=False),
                                          nn.Identity())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv3(F.relu(self.conv2(F.relu(self.conv1(x)))))
        y = y + (self.shortcut(x) if hasattr(self, "shortcut") else x)
        return F.relu(y) if self.final_relu else y


def stage(inputs: int, width: int, stride: int = 1, up: bool = False,
          final_relu: bool = True, mid: int | None = None) -> nn.Sequential:
    """A ConvBlock and an IdentityBlock (then a bilinear x2 where `up`)."""
    m = width if mid is None else mid
    blocks: list[nn.Module] = [
        Bottleneck(inputs, (m, m, width), stride, final_relu),
        Bottleneck(width, (m, m, width), 1, final_relu, project=False)]
    if up:
        blocks.append(nn.UpsamplingBilinear2d(scale_factor=2))
    return nn.Sequential(*blocks)


class ResNet45(nn.Module):
    """`ResNet45_10s`: (B, 6, H, W) raw input -> ((B, out, H, W), six laterals, coarse
    to fine: the maps entering layer6 ... layer10 and conv2)."""

    def __init__(self, w: int, out_channels: int, in_channels: int = 6) -> None:
        super().__init__()
        self.conv1 = nn.Sequential(nn.Conv2d(in_channels, w, 3, padding=1), nn.Identity(),
                                   nn.ReLU(True))
        self.layer1 = stage(w, w)
        self.layer2 = stage(w, 2 * w, stride=2)
        self.layer3 = stage(2 * w, 4 * w, stride=2)
        self.layer4 = stage(4 * w, 8 * w, stride=2)
        self.layer5 = stage(8 * w, 16 * w, stride=2)
        self.layer6 = stage(16 * w, 8 * w, up=True)
        self.layer7 = stage(8 * w, 4 * w, up=True)
        self.layer8 = stage(4 * w, 2 * w, up=True)
        self.layer9 = stage(2 * w, w, up=True)
        self.layer10 = stage(w, w // 2, up=True)
        self.conv2 = stage(w // 2, out_channels, final_relu=False, mid=w // 4)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        size = x.shape[-2:]
        x = transporter_normalise(x)
        for layer in (self.conv1, self.layer1, self.layer2, self.layer3, self.layer4,
                      self.layer5):
            x = layer(x)
        laterals = []
        for layer in (self.layer6, self.layer7, self.layer8, self.layer9, self.layer10,
                      self.conv2):
            laterals.append(x)
            x = layer(x)
        return F.interpolate(x, size=size, mode="bilinear", align_corners=False), laterals


class DoubleConv(nn.Module):
    """(3x3 convolution, BatchNorm, ReLU) twice: the U-Net stage's convolutions."""

    def __init__(self, inputs: int, outputs: int, mid: int) -> None:
        super().__init__()
        self.double_conv = nn.Sequential(
            nn.Conv2d(inputs, mid, 3, padding=1), nn.BatchNorm2d(mid), nn.ReLU(True),
            nn.Conv2d(mid, outputs, 3, padding=1), nn.BatchNorm2d(outputs), nn.ReLU(True))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.double_conv(x)


class Up(nn.Module):
    """x2 bilinear (corners aligned), zero-padded to the skip's size, [skip; x], DoubleConv."""

    def __init__(self, inputs: int, outputs: int) -> None:
        super().__init__()
        self.up = nn.Upsample(scale_factor=2, mode="bilinear", align_corners=True)
        self.conv = DoubleConv(inputs, outputs, inputs // 2)

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        x = self.up(x)
        dy, dx = skip.shape[-2] - x.shape[-2], skip.shape[-1] - x.shape[-1]
        x = F.pad(x, [dx // 2, dx - dx // 2, dy // 2, dy - dy // 2])
        return self.conv(torch.cat([skip, x], 1))


class ConvFusion(nn.Module):
    """[x1; x2], ReLU, 1x1 convolution without bias (`FusionConvLat`, `FusionConv`)."""

    def __init__(self, inputs: int, outputs: int) -> None:
        super().__init__()
        self.conv = nn.Sequential(nn.ReLU(True), nn.Conv2d(inputs, outputs, 1, bias=False))

    def forward(self, x1: torch.Tensor, x2: torch.Tensor) -> torch.Tensor:
        return self.conv(torch.cat([x1, x2], 1))


class FrozenCLIP(nn.Module):
    """The network's own copy of CLIP's visual half (`clip_rn50.visual`), never trained.
    batchnorm "train": its BatchNorms follow the network's train/eval mode, as in the
    official code, whose `train()` reaches them; "eval": always OpenAI's statistics."""

    def __init__(self, visual: ModifiedResNet, batchnorm: str) -> None:
        super().__init__()
        self.visual = visual.requires_grad_(False)
        self.batchnorm = batchnorm

    def train(self, mode: bool = True) -> FrozenCLIP:
        super().train(mode and self.batchnorm == "train")
        return self

    def forward(self, rgb: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        with torch.no_grad():
            x, maps = self.visual.features(rgb)
        return x, maps


class LingUNetLat(nn.Module):
    """`CLIPLingUNetLat`: (B, 6, H, W) raw input, the spatial stream's laterals, (B, E)
    sentences -> (B, out, H, W)."""

    def __init__(self, visual: ModifiedResNet, batchnorm: str, sentence_dim: int,
                 out_channels: int) -> None:
        super().__init__()
        c = visual.out_channels  # 2048 in RN50: 32 w
        w = c // 32
        self.clip_rn50 = FrozenCLIP(visual, batchnorm)
        self.lang_proj1 = nn.Linear(sentence_dim, c // 2)
        self.lang_proj2 = nn.Linear(sentence_dim, c // 4)
        self.lang_proj3 = nn.Linear(sentence_dim, c // 8)
        self.conv1 = nn.Sequential(nn.Conv2d(c, c // 2, 3, padding=1, bias=False), nn.ReLU(True))
        self.up1 = Up(c, c // 4)
        self.lat_fusion1 = ConvFusion(c // 4 + 16 * w, c // 4)
        self.up2 = Up(c // 2, c // 8)
        self.lat_fusion2 = ConvFusion(c // 8 + 8 * w, c // 8)
        self.up3 = Up(c // 4, c // 16)
        self.lat_fusion3 = ConvFusion(c // 16 + 4 * w, c // 16)
        self.layer1 = stage(2 * w, w, up=True)
        self.lat_fusion4 = ConvFusion(w + 2 * w, w)
        self.layer2 = stage(w, w // 2, up=True)
        self.lat_fusion5 = ConvFusion(w // 2 + w, w // 2)
        self.layer3 = stage(w // 2, w // 4, up=True)
        self.lat_fusion6 = ConvFusion(w // 4 + w // 2, w // 4)
        self.conv2 = nn.Sequential(nn.Conv2d(w // 4, out_channels, 1))

    def forward(self, x: torch.Tensor, lat: list[torch.Tensor],
                sentence: torch.Tensor) -> torch.Tensor:
        size = x.shape[-2:]
        y, maps = self.clip_rn50(clip_normalise(x))
        y = self.conv1(y.to(x.dtype))
        maps = [m.to(x.dtype) for m in maps]
        sentence = sentence.to(x.dtype)
        # language multiplied in before each U-Net stage (`lang_fusion_type: mult`)
        for i, (proj, up, fuse) in enumerate(((self.lang_proj1, self.up1, self.lat_fusion1),
                                              (self.lang_proj2, self.up2, self.lat_fusion2),
                                              (self.lang_proj3, self.up3, self.lat_fusion3))):
            y = y * proj(sentence)[:, :, None, None]
            y = fuse(up(y, maps[-2 - i]), lat[-6 + i])
        for i, (layer, fuse) in enumerate(((self.layer1, self.lat_fusion4),
                                           (self.layer2, self.lat_fusion5),
                                           (self.layer3, self.lat_fusion6))):
            y = fuse(layer(y), lat[-3 + i])
        return F.interpolate(self.conv2(y), size=size, mode="bilinear", align_corners=False)


class TwoStreamAttention(nn.Module):
    """`TwoStreamAttentionLangFusionLat`'s networks: spatial + semantic maps, added."""

    def __init__(self, visual: ModifiedResNet, batchnorm: str, sentence_dim: int) -> None:
        super().__init__()
        w = visual.out_channels // 32
        self.attn_stream_one = ResNet45(w, 1)
        self.attn_stream_two = LingUNetLat(visual, batchnorm, sentence_dim, 1)

    def forward(self, x: torch.Tensor, sentence: torch.Tensor) -> torch.Tensor:
        one, lat = self.attn_stream_one(x)
        return one + self.attn_stream_two(x, lat, sentence)


class TwoStreamTransport(nn.Module):
    """`TwoStreamTransportLangFusionLat`'s networks: key and query, each two streams
    joined by ReLU and a 1x1 convolution."""

    def __init__(self, visuals: tuple[ModifiedResNet, ModifiedResNet], batchnorm: str,
                 sentence_dim: int, dim: int) -> None:
        super().__init__()
        w = visuals[0].out_channels // 32
        self.key_stream_one = ResNet45(w, dim)
        self.key_stream_two = LingUNetLat(visuals[0], batchnorm, sentence_dim, dim)
        self.query_stream_one = ResNet45(w, dim)
        self.query_stream_two = LingUNetLat(visuals[1], batchnorm, sentence_dim, dim)
        self.fusion_key = ConvFusion(2 * dim, dim)
        self.fusion_query = ConvFusion(2 * dim, dim)

    def key(self, x: torch.Tensor, sentence: torch.Tensor) -> torch.Tensor:
        one, lat = self.key_stream_one(x)
        return self.fusion_key(one, self.key_stream_two(x, lat, sentence))

    def query(self, crops: torch.Tensor, sentence: torch.Tensor) -> torch.Tensor:
        one, lat = self.query_stream_one(crops)
        return self.fusion_query(one, self.query_stream_two(crops, lat, sentence))
