"""The Deng et al. network: text, depth-patch and graph-node tokens -> fusion -> heads.

Sequence given to the fusion transformer, per sample:

    [text class token, text tokens (L),
     depth class token, depth patches (P = (image_size / patch_size)^2),
     graph class token, graph nodes (N = num_points, padded ones masked)]

(with text_padding "clip_zeros" and fewer_points "repeat", `paper`'s, nothing is masked:
the official transformer attends all 78 + 197 + 201 tokens)

Every token also gets its modality's learned type token (0 text, 1 depth, 2 graph), text
and patches a learned position embedding; graph nodes get none, their identity is their
GNN embedding. Heads, one pair per arm:

    pick    a LayerNorm + linear score per graph node: (B, arms, N) logits, padded
            nodes at -1e4 (classification over the sampled points)
    place   BiFold's 1x1-conv decoder (baselines/common/decoder.py: Deng's ConvDecoder
            with a ReLU after each convolution but the last; without it, as the
            official one is, with `place_relu` False: activation "none") on the
            patch tokens: (B, arms, H, W) logits; with
            `place_conditioning` "pick" the picked node's fused token, through a linear
            layer per arm, is added to every patch token first (the labelled node when
            `pick_nodes` is given, as in training, else the most likely one)
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from baselines.common.decoder import HeatmapDecoder
from baselines.common.fusion import fusion_encoder
from baselines.deng.config import DengConfig
from baselines.deng.fusion import ViTFusion
from baselines.deng.gnn import EdgeGNN, load_encoder
from baselines.deng.graph import radius_graph
from baselines.deng.text import load_text_encoder

# the depth ViT's input channels per depth_input (baselines/deng/points.py `depth_channels`)
DEPTH_CHANNELS = {"mask_height": 2, "masked_depth": 1}
PADDED_LOGIT = -1e4  # a padded node's pick logit: exp(-1e4) is 0 in every float type
TEXT, DEPTH, GRAPH = 0, 1, 2


def _trunc_normal(*shape: int) -> nn.Parameter:
    p = nn.Parameter(torch.zeros(*shape))
    nn.init.trunc_normal_(p, std=0.02)
    return p


def _token(init: str, *shape: int) -> nn.Parameter:
    """A learned token or position embedding: N(0, 0.02) truncated, or (token_init
    "randn") the official torch.randn."""
    return _trunc_normal(*shape) if init == "trunc_normal" else nn.Parameter(torch.randn(*shape))


class DengModel(nn.Module):
    """forward(depth_input, points, points_valid, instructions) -> (pick, place) logits.

    depth_input (B, C, H, W) float (points.py `depth_channels`); points (B, N, 3) world
    points, padded; points_valid (B, N) bool. `load_pretrained=False` skips reading
    `graph_encoder_path` (a checkpoint's weights replace it anyway) but still freezes it.
    The official code's options (DengConfig: fusion_block, final_norm, text_projection,
    place_relu, token_init) choose its parts where they differ from ours.
    """

    def __init__(self, config: DengConfig, load_pretrained: bool = True) -> None:
        super().__init__()
        self.config = config
        width = config.fusion_dim
        init = config.token_init
        self.text = load_text_encoder(config)
        if config.text_projection:
            self.text_proj: nn.Module = nn.Linear(self.text.dim, width)
        elif self.text.dim != width:
            raise ValueError(f"text_projection False needs the text tower's width "
                             f"{self.text.dim} to be fusion_dim (got {width})")
        else:  # the official CLIP states enter the fusion as they are
            self.text_proj = nn.Identity()
        self.text_pos = _token(init, 1, config.text_max_length + 1, width)
        self.grid = config.image_size // config.patch_size
        self.patches = self.grid**2
        self.patch_embed = nn.Conv2d(DEPTH_CHANNELS[config.depth_input], width,
                                     config.patch_size,
                                     stride=config.patch_size)  # linear patch embedding
        self.image_pos = _token(init, 1, self.patches + 1, width)
        self.gnn = EdgeGNN(config.gnn_dim, config.gnn_blocks)
        if config.graph_encoder in ("pretrained", "frozen"):
            if load_pretrained and config.graph_encoder == "pretrained":
                load_encoder(self.gnn, config.graph_encoder_path)
            self.gnn.requires_grad_(False)
        self.graph_proj = nn.Linear(config.gnn_dim, width)
        self.class_tokens = _token(init, 3, width)  # text, depth, graph
        self.type_tokens = nn.Embedding(3, width)
        if init == "trunc_normal":
            nn.init.trunc_normal_(self.type_tokens.weight, std=0.02)
        else:  # the official init_weights: N(0, 0.02)
            nn.init.normal_(self.type_tokens.weight, std=0.02)
        self.fusion = (fusion_encoder(config, width) if config.fusion_block == "torch"
                       else ViTFusion(config, width))
        self.norm = nn.LayerNorm(width) if config.final_norm else nn.Identity()
        self.pick = nn.ModuleList(nn.Sequential(nn.LayerNorm(width), nn.Linear(width, 1))
                                  for _ in range(config.arms))
        activation = "relu" if config.place_relu else "none"  # none: the official decoder
        self.place = nn.ModuleList(HeatmapDecoder(width, config.patch_size, activation)
                                   for _ in range(config.arms))
        self.pick_to_place = (nn.ModuleList(nn.Linear(width, width) for _ in range(config.arms))
                              if config.place_conditioning == "pick" else None)

    def _lead(self, kind: int, tokens: torch.Tensor) -> torch.Tensor:
        """The modality's class token, then `tokens`, all plus its type token."""
        lead = self.class_tokens[kind].expand(tokens.shape[0], 1, -1).to(tokens.dtype)
        return torch.cat([lead, tokens], 1) + self.type_tokens.weight[kind].to(tokens.dtype)

    def encode_depth(self, depth_input: torch.Tensor) -> torch.Tensor:
        """(B, 2, H, W) -> (B, 1 + P, width), resized to image_size first."""
        size = self.config.image_size
        x = depth_input.float()
        if tuple(x.shape[-2:]) != (size, size):
            x = F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False,
                              antialias=True)
        patches = self.patch_embed(x).flatten(2).transpose(1, 2)
        return self._lead(DEPTH, patches) + self.image_pos

    def encode_graph(self, points: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """(B, N, 3), (B, N) -> (B, 1 + N, width); padded nodes' embeddings are zeros."""
        graph = radius_graph(points.float(), valid, self.config.radius)
        nodes = self.gnn(graph)
        padded = nodes.new_zeros(*valid.shape, nodes.shape[-1])
        padded[graph.valid] = nodes
        return self._lead(GRAPH, self.graph_proj(padded))

    def forward(self, depth_input: torch.Tensor, points: torch.Tensor,
                points_valid: torch.Tensor, instructions: list[str],
                pick_nodes: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """pick_nodes (B, arms) int: the picked node per head, for a pick-conditioned
        place (ignored otherwise); None picks the most likely node."""
        b = depth_input.shape[0]
        size = (int(depth_input.shape[-2]), int(depth_input.shape[-1]))
        valid = points_valid.to(torch.bool)
        image = self.encode_depth(depth_input)
        graph = self.encode_graph(points, valid)
        text, text_pads = self.text(list(instructions))
        text = self._lead(TEXT, self.text_proj(text.to(image.dtype)))
        text = text + self.text_pos[:, :text.shape[1]]
        device = depth_input.device
        no = torch.zeros(b, 1, dtype=torch.bool, device=device)
        pads = torch.cat([no, text_pads.to(device),
                          torch.zeros(b, self.patches + 1, dtype=torch.bool, device=device),
                          no, ~valid], 1)  # True = a key no query may attend to
        if self.config.fusion_block == "vit" and not bool(pads.any()):
            pads = None  # the official transformer's unmasked attention, exactly
        fused = self.norm(self.fusion(torch.cat([text, image, graph], 1),
                                      src_key_padding_mask=pads))
        n = valid.shape[1]
        nodes = fused[:, -n:]
        start = text.shape[1] + 1
        patches = fused[:, start:start + self.patches]
        pick = torch.stack([head(nodes)[..., 0] for head in self.pick], 1)
        pick = pick.masked_fill(~valid[:, None], PADDED_LOGIT)
        if self.pick_to_place is None:
            place = torch.stack([head(patches, size) for head in self.place], 1)
            return pick, place
        chosen = pick.argmax(-1) if pick_nodes is None else pick_nodes.to(pick.device).long()
        rows = torch.arange(b, device=pick.device)
        place = torch.stack([
            head(patches + condition(nodes[rows, chosen[:, arm]])[:, None], size)
            for arm, (head, condition) in enumerate(zip(self.place, self.pick_to_place,
                                                        strict=True))], 1)
        return pick, place
