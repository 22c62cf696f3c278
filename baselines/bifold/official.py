"""The names the BiFold official code gives our `paper` model's weights.

Its trainer (bifold/__main__.py `Trainer.save_model`) saves `torch.save({"epoch": ...,
"random_states": ..., "model": model.state_dict(), "optimizer": ...})` as
checkpoints/last.pth (and best.pth), where `model` is `SiglipSequential` (bifold/models/
siglip.py; `SigLip` without context). Its module tree, and ours (baselines/bifold/
model.py):

    siglip_model.model.{vision,text}_model.*   peft's LoraModel around the joint
                                               SiglipModel; ours: the two towers
                                               `vision.*`, `text.tower.*`, adapters
                                               injected per tower (adapter "default"
                                               here, "siglip_adapter" there)
    text_token, image_token                    the same names
    context_pos_embedding                      frame_pos (frame_positions "context")
    pick_place.fusion.token_type_embeddings    token_types
    pick_place.fusion.transformer_encoder      fusion (baselines/common/fusion.py
                                               `PreNormTransformer`)
    pick_place.{pick,place}_decoder.decoder_net.{0,2,4,6,8}
                                               {pick,place}.convs.{0..4} (the odd
                                               indices are its Upsample layers)

docs/bifold.md, "Official weights", lists every name. The converter refuses a file of
the bimanual model (left_/right_ decoders) or of another architecture key by key
(baselines/common/official_weights.py).
"""

from __future__ import annotations

from torch import nn

from baselines.bifold.config import BiFoldConfig
from baselines.common.official_weights import OfficialNames

OFFICIAL_ADAPTER = "siglip_adapter"  # bifold/models/siglip.py `SigLip.__init__`
FUSION = r"pick_place\.fusion\.transformer_encoder\.layers\.(\d+)"
DECODER = r"pick_place\.(pick|place)_decoder\.decoder_net"


def _tower_prefix(model: nn.Module, ours: str, inner: str) -> str:
    """Our prefix of a tower's weights: transformers releases differ in whether a
    SigLIP tower's module keeps its `vision_model.` / `text_model.` level."""
    nested = f"{ours}{inner}."
    return nested if any(k.startswith(nested) for k in model.state_dict()) else ours


def official_names(config: BiFoldConfig, model: nn.Module) -> OfficialNames:
    """The official names of `model`'s weights (a `paper`-architecture BiFoldModel)."""
    vision = _tower_prefix(model, "vision.", "vision_model")
    text = _tower_prefix(model, "text.tower.", "text_model")
    keys = model.state_dict()
    rules: list[tuple[str, str]] = []
    for inner, ours in (("vision_model", vision), ("text_model", text)):
        tower = rf"siglip_model\.model\.{inner}\."
        rules.append((rf"{tower}(.+)\.lora_(A|B)\.{OFFICIAL_ADAPTER}\.weight",
                      rf"{ours}\1.lora_\2.default.weight"))
        if any(k.startswith(ours) and ".base_layer." in k for k in keys):
            # peft releases before 0.7 kept an adapted layer's own weights unnested
            rules.append((rf"{tower}(.+\.(?:q_proj|v_proj))\.(weight|bias)",
                          rf"{ours}\1.base_layer.\2"))
        rules.append((rf"{tower}(.+)", rf"{ours}\1"))
    rules += [
        (r"text_token", "text_token"),
        (r"image_token", "image_token"),
        (r"context_pos_embedding", "frame_pos"),
        (r"pick_place\.fusion\.token_type_embeddings\.weight", "token_types.weight"),
        (rf"{FUSION}\.0\.norm\.(weight|bias)", r"fusion.layers.\1.attn.norm.\2"),
        (rf"{FUSION}\.0\.fn\.to_qkv\.weight", r"fusion.layers.\1.attn.qkv.weight"),
        (rf"{FUSION}\.0\.fn\.to_out\.0\.(weight|bias)", r"fusion.layers.\1.attn.out.\2"),
        (rf"{FUSION}\.1\.norm\.(weight|bias)", r"fusion.layers.\1.ff.norm.\2"),
        (rf"{FUSION}\.1\.fn\.net\.(0|3)\.(weight|bias)", r"fusion.layers.\1.ff.net.\2.\3"),
    ]
    # decoder_net interleaves the five 1x1 convolutions with four Upsample layers
    rules += [(rf"{DECODER}\.{2 * k}\.(weight|bias)", rf"\1.convs.{k}.\2") for k in range(5)]
    ignored = (
        (r"siglip_model\.model\.logit_(scale|bias)",
         "SigLIP's contrastive temperature and bias: BiFold reads the towers' tokens only"),
        (r".*\.position_ids",
         "a buffer of position indices that older transformers releases saved"),
    )
    return OfficialNames(rules=tuple(rules), ignored=ignored)
