"""Weights saved by Deng et al.'s official code, renamed into our `paper` model.

Their train.py saves `{"model": model.state_dict(), "optimizer": ...}` every ten epochs
(train/trained_models/<name>/model/epoch<N>.pth); `model` is Model/model.py `GraphDepth`:

    clip_encoder.*            the whole of OpenAI's CLIP RN50 (clip.load), frozen: its
                              text transformer is ours (a CLIPTextModel); the ResNet,
                              text_projection and logit_scale are never used
    text_token, image_token, graph_token    (1, 1, dim) class tokens: our class_tokens
    text_pos_embedding, image_pos_embedding, token_type_embeddings
    image_to_patch_embedding.1             Linear on (p1 p2 c) patches: our Conv2d
    graph_encoder.dyn_models.{encoder,processor}.*   VCD's edge GNN, frozen
    graph_project, transformer_encoder.layers.*, pick_decoder, place_decoder.decoder_net

docs/deng.md, "Against the official code", tabulates the mapping. Two layouts differ:
CLIP's attention keeps q, k and v in one `in_proj_weight` (split here into CLIPTextModel's
three projections) and the three class tokens are three tensors (stacked here); the
patch embedding's Linear weight becomes the equivalent convolution's.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from baselines.common.official_weights import OfficialNames, OfficialWeightsError
from baselines.deng.config import DengConfig

CLASS_TOKENS = ("text_token", "image_token", "graph_token")  # our class_tokens' order
GNN = r"graph_encoder\.dyn_models\."
CLIP = r"clip_encoder\."
BLOCK = r"clip_encoder\.transformer\.resblocks\.(\d+)\."
FUSION = r"transformer_encoder\.layers\.(\d+)\."
P = r"(weight|bias)"

# the official architecture's options (DengConfig), without which the names cannot fit
OFFICIAL_LAYOUT = {"fusion_block": "vit", "text_projection": False, "final_norm": False}


def gnn_rules(official: str, ours: str) -> tuple[tuple[str, str], ...]:
    """VCD's edge GNN (Model/vcd.py `GNN`) under the official prefix `official` -> our
    EdgeGNN (baselines/deng/gnn.py) under `ours`."""
    return (
        (rf"{official}encoder\.(node|edge)_encoder\.model\.(\d)\.{P}", rf"{ours}\1_encoder.\2.\3"),
        (rf"{official}processor\.gns\.(\d+)\.model\.(edge|node|global)_model\.model\.(\d)\.{P}",
         rf"{ours}blocks.\1.\2_model.mlp.\3.\4"),
    )


def expand(official: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Split CLIP's fused in_proj (q, k, v stacked on dim 0) into three named parts, and
    stack the three class tokens into one tensor, `class_tokens`."""
    out: dict[str, torch.Tensor] = {}
    for name, tensor in official.items():
        if name.endswith(("attn.in_proj_weight", "attn.in_proj_bias")):
            for part, chunk in zip("qkv", tensor.chunk(3, 0), strict=True):
                out[f"{name}.{part}"] = chunk
        elif name not in CLASS_TOKENS:
            out[name] = tensor
    present = [name for name in CLASS_TOKENS if name in official]
    if present:
        missing = [name for name in CLASS_TOKENS if name not in official]
        if missing:
            raise OfficialWeightsError(f"missing key {missing[0]!r} (class_tokens needs "
                                       f"{', '.join(CLASS_TOKENS)})")
        out["class_tokens"] = torch.cat([official[n].reshape(1, -1) for n in CLASS_TOKENS])
    return out


def patch_weight(config: DengConfig) -> Any:
    """The official Linear over (p1 p2 c)-flattened patches (dim, p*p*c) as our
    Conv2d's (dim, c, p, p): the same function of the image."""
    p = config.patch_size

    def convert(weight: torch.Tensor) -> torch.Tensor:
        if weight.ndim != 2 or weight.shape[1] % (p * p):
            return weight  # the shape check then names the key
        return weight.reshape(weight.shape[0], p, p, -1).permute(0, 3, 1, 2)

    return convert


def official_names(config: DengConfig, model: nn.Module) -> OfficialNames:
    """How GraphDepth's state_dict names our DengModel of `config` (the module
    docstring); refused unless `config` has the official layout (the `paper` preset's)."""
    for name, value in OFFICIAL_LAYOUT.items():
        if getattr(config, name) != value:
            raise OfficialWeightsError(f"official Deng weights need {name}={value!r} (the "
                                       f"paper preset's), got {getattr(config, name)!r}")
    keys = model.state_dict()
    # transformers 4 nests CLIPTextModel's weights under text_model., 5 does not
    text = ("text.tower.text_model." if "text.tower.text_model.final_layer_norm.weight" in keys
            else "text.tower.")
    place = tuple((rf"place_decoder\.decoder_net\.{2 * i}\.{P}", rf"place.0.convs.{i}.\1")
                  for i in range(len(model.place[0].convs)))
    rules = (
        ("class_tokens", "class_tokens"),
        ("text_pos_embedding", "text_pos"),
        ("image_pos_embedding", "image_pos"),
        ("token_type_embeddings.weight", "type_tokens.weight"),
        (rf"image_to_patch_embedding\.1\.{P}", r"patch_embed.\1"),
        (rf"graph_project\.{P}", r"graph_proj.\1"),
        *gnn_rules(GNN, "gnn."),
        (rf"{FUSION}0\.norm\.{P}", r"fusion.layers.\1.attn_norm.\2"),
        (rf"{FUSION}0\.fn\.to_qkv\.weight", r"fusion.layers.\1.to_qkv.weight"),
        (rf"{FUSION}0\.fn\.to_out\.0\.{P}", r"fusion.layers.\1.to_out.\2"),
        (rf"{FUSION}1\.norm\.{P}", r"fusion.layers.\1.ff_norm.\2"),
        (rf"{FUSION}1\.fn\.net\.(0|3)\.{P}", r"fusion.layers.\1.ff.\2.\3"),
        (rf"pick_decoder\.(0|1)\.{P}", r"pick.0.\1.\2"),
        *place,
        (rf"{CLIP}token_embedding\.weight", rf"{text}embeddings.token_embedding.weight"),
        (rf"{CLIP}positional_embedding", rf"{text}embeddings.position_embedding.weight"),
        (rf"{BLOCK}attn\.in_proj_{P}\.(q|k|v)", rf"{text}encoder.layers.\1.self_attn.\3_proj.\2"),
        (rf"{BLOCK}attn\.out_proj\.{P}", rf"{text}encoder.layers.\1.self_attn.out_proj.\2"),
        (rf"{BLOCK}ln_(1|2)\.{P}", rf"{text}encoder.layers.\1.layer_norm\2.\3"),
        (rf"{BLOCK}mlp\.c_fc\.{P}", rf"{text}encoder.layers.\1.mlp.fc1.\2"),
        (rf"{BLOCK}mlp\.c_proj\.{P}", rf"{text}encoder.layers.\1.mlp.fc2.\2"),
        (rf"{CLIP}ln_final\.{P}", rf"{text}final_layer_norm.\1"),
    )
    ignored = (
        (rf"{CLIP}visual\..*", "CLIP RN50's image tower: GraphDepth never runs it"),
        (rf"{CLIP}(text_projection|logit_scale)",
         "CLIP's pooled-text projection and logit scale: the per-token states are used"),
    )
    return OfficialNames(rules=rules, ignored=ignored,
                         transforms=(("patch_embed.weight", patch_weight(config)),),
                         expand=expand)


def vcd_names() -> OfficialNames:
    """VCD's own file (the official repo's train/vsbl_edge_best.pth: {"encoder": ...,
    "processor": ..., ...}, flattened to "encoder.*", "processor.*") -> our EdgeGNN; its
    edge decoder and optimiser state are not the encoder's."""
    return OfficialNames(rules=gnn_rules("", ""),
                         ignored=((r"(?!encoder\.|processor\.).*", "not the encoder"),))
