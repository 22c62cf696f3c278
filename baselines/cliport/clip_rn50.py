"""CLIP RN50, the image and sentence encoders of the official CLIPort, under OpenAI's
parameter names, so that OpenAI's weights load by name.

    visual   OpenAI's "modified ResNet": a 3-convolution stem, then bottleneck stages whose
             strided blocks downsample by average pooling; `features` stops before the
             attention pool, as CLIPort's `prepool_im` does, and returns every stage's
             map (the U-Net skips of its decoder)
    text     the causal transformer; the sentence is the end-of-text token's feature
             through `text_projection`

Written here rather than imported: the libraries that build RN50 (open_clip, timm) import
torchvision, whose PyPI wheel needs the CUDA build of torch (docs/cliport.md, "CLIP RN50").
The weights come from a hub id (`timm/resnet50_clip.openai`, open_clip's copy of OpenAI's
file), a local directory holding such a file, or a file: OpenAI's `RN50.pt` (a TorchScript
archive) or any state dict under OpenAI's names. `vision_model=""` gives random weights.
CLIPort never uses the attention pool or the logit scale; they are left out of the model
and dropped from the file.
"""

from __future__ import annotations

import re
from collections import OrderedDict
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from baselines.cliport.config import clip_config

HUB_FILES = ("open_clip_model.safetensors", "open_clip_pytorch_model.bin")
# in OpenAI's files, unused by CLIPort (it stops before the attention pool, and compares
# no image with any sentence): dropped on loading
UNUSED = (r"visual\.attnpool\..*", r"logit_scale", r"input_resolution", r"context_length",
          r"vocab_size")
TEXT_KEYS = (r"(?:transformer\..*|token_embedding\..*|positional_embedding|ln_final\..*"
             r"|text_projection)")


class LayerNorm(nn.LayerNorm):
    """LayerNorm computed in float32 whatever the input's dtype (CLIP's, for half weights)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return super().forward(x.float()).to(x.dtype)


class Bottleneck(nn.Module):
    """1x1, 3x3, (average pool when strided), 1x1 x4; the shortcut pools, then projects."""

    expansion = 4

    def __init__(self, inplanes: int, planes: int, stride: int = 1) -> None:
        super().__init__()
        out = planes * self.expansion
        self.conv1 = nn.Conv2d(inplanes, planes, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.avgpool = nn.AvgPool2d(stride) if stride > 1 else nn.Identity()
        self.conv3 = nn.Conv2d(planes, out, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(out)
        self.downsample = None
        if stride > 1 or inplanes != out:
            self.downsample = nn.Sequential(OrderedDict([
                ("-1", nn.AvgPool2d(stride)), ("0", nn.Conv2d(inplanes, out, 1, bias=False)),
                ("1", nn.BatchNorm2d(out))]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.avgpool(F.relu(self.bn2(self.conv2(y))))
        y = self.bn3(self.conv3(y))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class ModifiedResNet(nn.Module):
    """(B, 3, H, W) CLIP-normalised RGB -> (the last stage's map, every map `prepool_im`
    keeps: the stem's three convolutions, its pool, the four stages)."""

    def __init__(self, layers: list[int], width: int) -> None:
        super().__init__()
        half = width // 2
        self.conv1 = nn.Conv2d(3, half, 3, stride=2, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(half)
        self.conv2 = nn.Conv2d(half, half, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(half)
        self.conv3 = nn.Conv2d(half, width, 3, padding=1, bias=False)
        self.bn3 = nn.BatchNorm2d(width)
        self.avgpool = nn.AvgPool2d(2)
        inplanes = width
        for i, blocks in enumerate(layers):
            planes, stride = width * 2 ** i, 1 if i == 0 else 2
            stage = [Bottleneck(inplanes, planes, stride)]
            inplanes = planes * Bottleneck.expansion
            stage += [Bottleneck(inplanes, planes) for _ in range(blocks - 1)]
            self.add_module(f"layer{i + 1}", nn.Sequential(*stage))
        self.out_channels = inplanes

    def features(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        maps = []
        x = x.to(self.conv1.weight.dtype)
        for conv, bn in ((self.conv1, self.bn1), (self.conv2, self.bn2), (self.conv3, self.bn3)):
            x = F.relu(bn(conv(x)))
            maps.append(x)
        x = self.avgpool(x)
        maps.append(x)
        for stage in (self.layer1, self.layer2, self.layer3, self.layer4):
            x = stage(x)
            maps.append(x)
        return x, maps


class ResidualAttentionBlock(nn.Module):
    def __init__(self, width: int, heads: int) -> None:
        super().__init__()
        self.attn = nn.MultiheadAttention(width, heads, batch_first=True)
        self.ln_1 = LayerNorm(width)
        self.mlp = nn.Sequential(OrderedDict([("c_fc", nn.Linear(width, 4 * width)),
                                              ("gelu", QuickGELU()),
                                              ("c_proj", nn.Linear(4 * width, width))]))
        self.ln_2 = LayerNorm(width)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        y = self.ln_1(x)
        x = x + self.attn(y, y, y, need_weights=False, attn_mask=mask)[0]
        return x + self.mlp(self.ln_2(x))


class QuickGELU(nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * torch.sigmoid(1.702 * x)


class Transformer(nn.Module):
    def __init__(self, width: int, layers: int, heads: int) -> None:
        super().__init__()
        self.resblocks = nn.ModuleList(ResidualAttentionBlock(width, heads)
                                       for _ in range(layers))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n = x.shape[1]
        causal = torch.full((n, n), float("-inf"), device=x.device).triu(1).to(x.dtype)
        for block in self.resblocks:
            x = block(x, causal)
        return x


class TextTower(nn.Module):
    """(B, L) token ids, (B,) lengths -> (B, embed_dim) sentences: the last unpadded token
    (CLIP's end-of-text, where it pools; the tokenizer appends it after truncating)
    through the projection. Causal, so the padding after it changes nothing."""

    def __init__(self, config: dict[str, Any]) -> None:
        super().__init__()
        width = config["text_width"]
        self.token_embedding = nn.Embedding(config["vocab_size"], width)
        self.positional_embedding = nn.Parameter(torch.empty(config["context_length"], width))
        self.transformer = Transformer(width, config["text_layers"], config["text_heads"])
        self.ln_final = LayerNorm(width)
        self.text_projection = nn.Parameter(torch.empty(width, config["embed_dim"]))
        nn.init.normal_(self.token_embedding.weight, std=0.02)
        nn.init.normal_(self.positional_embedding, std=0.01)
        nn.init.normal_(self.text_projection, std=width ** -0.5)

    def forward(self, tokens: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        dtype = self.text_projection.dtype
        n = tokens.shape[1]
        x = (self.token_embedding(tokens) + self.positional_embedding[:n]).to(dtype)
        x = self.ln_final(self.transformer(x))
        last = (lengths.to(tokens.device).clamp(min=1) - 1)
        return x[torch.arange(x.shape[0], device=x.device), last] @ self.text_projection


def half_weights(module: nn.Module) -> None:
    """OpenAI's fp16 CLIP (its `convert_weights`, which CLIPort's `build_model` applies):
    convolution, linear and attention weights and the projections in half precision, the
    normalisation layers and embeddings kept in float32."""
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.Linear, nn.MultiheadAttention)):
            for p in m.parameters(recurse=False):
                p.data = p.data.half()
    if isinstance(module, TextTower):
        module.text_projection.data = module.text_projection.data.half()


def read_clip_file(source: str) -> dict[str, torch.Tensor]:
    """OpenAI-named tensors from a hub id, a directory or a file (module docstring)."""
    path = Path(source)
    if path.is_dir():
        found = [path / name for name in HUB_FILES if (path / name).is_file()]
        if not found:
            raise FileNotFoundError(f"{path} holds none of {', '.join(HUB_FILES)}")
        path = found[0]
    elif not path.exists():
        if not re.fullmatch(r"[\w.-]+/[\w.-]+", source):
            raise FileNotFoundError(f"vision_model {source!r} is neither a file, a directory "
                                    "nor a hub id (ORG/NAME)")
        path = Path(hub_file(source))
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        return dict(load_file(str(path), device="cpu"))
    try:
        loaded = torch.load(path, map_location="cpu", weights_only=True)
    except RuntimeError as e:
        if "TorchScript" not in str(e) and "jit" not in str(e):
            raise
        # OpenAI's own RN50.pt is a TorchScript archive; its state dict holds the weights
        loaded = torch.jit.load(str(path), map_location="cpu").state_dict()
    if isinstance(loaded, dict) and isinstance(loaded.get("state_dict"), dict):
        loaded = loaded["state_dict"]
    return {k: v for k, v in loaded.items() if isinstance(v, torch.Tensor)}


def hub_file(repo: str) -> str:
    """The first of HUB_FILES the hub repository has (from the cache with HF_HUB_OFFLINE)."""
    from huggingface_hub import hf_hub_download
    from huggingface_hub.errors import EntryNotFoundError

    for name in HUB_FILES:
        try:
            return hf_hub_download(repo, name)
        except EntryNotFoundError:
            continue
    raise FileNotFoundError(f"hub repository {repo!r} has none of {', '.join(HUB_FILES)}")


def clip_parts(state: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor],
                                                        dict[str, torch.Tensor]]:
    """(visual, text) state dicts from an OpenAI-named CLIP state dict, the unused parts
    dropped; any other key is refused in one line naming it."""
    visual, text = {}, {}
    for key, value in state.items():
        if any(re.fullmatch(p, key) for p in UNUSED):
            continue
        if key.startswith("visual."):
            visual[key[len("visual."):]] = value
        elif re.fullmatch(TEXT_KEYS, key):
            text[key] = value
        else:
            raise ValueError(f"unexpected key {key!r} in the CLIP weights (not OpenAI's RN50 "
                             "layout)")
    return visual, text


def load_into(module: nn.Module, state: dict[str, torch.Tensor], what: str) -> None:
    """Every tensor of `module` from `state`, shapes checked; one line names a misfit."""
    own = module.state_dict()
    for key in own:
        if key not in state:
            raise ValueError(f"the CLIP weights lack {what}.{key}")
        if tuple(state[key].shape) != tuple(own[key].shape):
            raise ValueError(f"the CLIP weights' {what}.{key} has shape "
                             f"{tuple(state[key].shape)}, the model needs {tuple(own[key].shape)}"
                             " (another CLIP than clip_config's?)")
    extra = sorted(set(state) - set(own))
    if extra:
        raise ValueError(f"unexpected key {what}.{extra[0]} in the CLIP weights")
    module.load_state_dict({k: v.to(own[k].dtype) for k, v in state.items()})


def build_clip(source: str, overrides: dict[str, Any]) -> tuple[ModifiedResNet, TextTower]:
    """CLIP's visual and text halves from clip_config; with `source`, OpenAI's weights."""
    config = clip_config(overrides)
    visual = ModifiedResNet(config["vision_layers"], config["vision_width"])
    text = TextTower(config)
    if source:
        visual_state, text_state = clip_parts(read_clip_file(source))
        load_into(visual, visual_state, "visual")
        load_into(text, text_state, "text")
    return visual, text

