"""The names of weights saved by the official Foldsformer code, as our `paper` model's.

The official train.py (Murkey8895/foldsformer) saves `{"model": model.state_dict(),
"optimizer": ...}` as `epoch{N}.pth` every 5 epochs (the released weights are such a
file); `read_state_dict` (baselines/common/official_weights.py) takes the "model" entry.
Its modules (Model/net.py `Foldsformer`): `encoder` (PatchEmbed `patch_embed.proj`,
`pos_embed` (1, N, D), `time_embed` (1, T, D), `blocks.i` of `Block`, `norm`) and two
`Decoder`s, `decoder_pick` / `decoder_place`, whose `decoder_net` Sequential holds the
convolutions at even indices (the upsamplings between them have no weights). Every
official tensor has one counterpart of the same shape in our model built with
`block="official"` (baselines/foldsformer/official_block.py keeps the official module
structure); only the embeddings' layout differs, by a unit axis. docs/foldsformer.md,
"Official weights", lists the mapping.
"""

from __future__ import annotations

import re

import torch

from baselines.common.official_weights import OfficialNames, OfficialWeightsError
from baselines.foldsformer.config import FoldsformerConfig

__all__ = ["BLOCK_NAMES", "official_names"]

# official Block submodule -> ours (OfficialBlock)
BLOCK_NAMES = (
    ("norm1", "spatial_norm"),
    ("attn", "spatial"),
    ("temporal_norm1", "temporal_norm"),
    ("temporal_attn", "temporal"),
    ("temporal_fc", "temporal_fc"),
    ("fusion_norm", "cross_norm"),
    ("fusion_attn", "cross"),
    ("norm2", "mlp_norm"),
    ("mlp.fc1", "mlp.0"),
    ("mlp.fc2", "mlp.3"),
)
# the official Decoder's Sequential: convolution k at index 2k
DECODER_CONVS = 5


def _rules() -> tuple[tuple[str, str], ...]:
    rules = [
        (r"encoder\.pos_embed", "position"),
        (r"encoder\.time_embed", "time"),
        (r"encoder\.patch_embed\.proj\.(weight|bias)", r"patch_embed.\1"),
        (r"encoder\.norm\.(weight|bias)", r"norm.\1"),
    ]
    for official, ours in BLOCK_NAMES:
        name = re.escape(official)
        rules.append((rf"encoder\.blocks\.(\d+)\.{name}\.(\w+(?:\.\w+)?)",
                      rf"blocks.\1.{ours}.\2"))
    for head in ("pick", "place"):
        for k in range(DECODER_CONVS):
            rules.append((rf"decoder_{head}\.decoder_net\.{2 * k}\.(weight|bias)",
                          rf"{head}.convs.{k}.\1"))
    return tuple(rules)


RULES = _rules()
# (1, N, D) -> our (1, 1, N, D); (1, T, D) -> our (1, T, 1, D)
TRANSFORMS = (
    ("position", lambda t: t[:, None] if t.ndim == 3 else t),
    ("time", lambda t: t[:, :, None] if t.ndim == 3 else t),
)


def official_names(config: FoldsformerConfig, model: torch.nn.Module) -> OfficialNames:
    """The official names of a model built with the official block (the `paper` preset or
    a resized one); another block has no official counterpart: refused in one line."""
    if config.block != "official":
        raise OfficialWeightsError(f"official Foldsformer weights fit block='official' (the "
                                   f"paper preset), not block={config.block!r}")
    return OfficialNames(rules=RULES, transforms=TRANSFORMS, prefixes=("module.",))
