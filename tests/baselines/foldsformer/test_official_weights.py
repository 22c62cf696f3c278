"""Weights saved by the official Foldsformer code load into our `paper` model: a state dict
the test writes under the official names and shapes (Murkey8895/foldsformer, Model/net.py:
`Foldsformer` = `encoder` + `decoder_pick` / `decoder_place`; train.py saves {"model":
state_dict, "optimizer": ...}), at a reduced size, through `load_official`; an action comes
out and every tensor lands where the mapping says; a wrong and a missing key are refused
in one line naming them."""

from __future__ import annotations

from dataclasses import asdict, replace
from itertools import pairwise

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.common.official_weights import OfficialWeightsError  # noqa: E402
from baselines.foldsformer.config import PRESETS  # noqa: E402
from baselines.foldsformer.method import FoldsformerMethod  # noqa: E402
from harness.camera import Camera  # noqa: E402
from harness.types import Keyframe, Observation  # noqa: E402

# the paper preset at a reduced size: 64 px (4 x 4 patches), 2 blocks 32 wide, 4 heads
CONFIG = replace(PRESETS["paper"], image_size=64, width=32, layers=2, heads=4)
IMAGE = 224


def official_state(config=CONFIG, seed: int = 0) -> dict[str, torch.Tensor]:
    """A state dict under the official module names and shapes (read from the official
    Model/net.py), random values."""
    g = torch.Generator().manual_seed(seed)
    d, n, t = config.width, (config.image_size // config.patch_size) ** 2, config.frames
    hidden = int(d * config.mlp_ratio)
    shapes = {"encoder.pos_embed": (1, n, d), "encoder.time_embed": (1, t, d),
              "encoder.patch_embed.proj.weight": (d, 1, config.patch_size, config.patch_size),
              "encoder.patch_embed.proj.bias": (d,),
              "encoder.norm.weight": (d,), "encoder.norm.bias": (d,)}
    for i in range(config.layers):
        b = f"encoder.blocks.{i}."
        for norm in ("norm1", "temporal_norm1", "fusion_norm", "norm2"):
            shapes |= {f"{b}{norm}.weight": (d,), f"{b}{norm}.bias": (d,)}
        for attn in ("attn", "temporal_attn"):  # Attention(qkv_bias=False)
            shapes |= {f"{b}{attn}.qkv.weight": (3 * d, d), f"{b}{attn}.proj.weight": (d, d),
                       f"{b}{attn}.proj.bias": (d,)}
        shapes |= {f"{b}temporal_fc.weight": (d, d), f"{b}temporal_fc.bias": (d,),
                   f"{b}fusion_attn.fc_q.weight": (d, d), f"{b}fusion_attn.fc_k.weight": (d, d),
                   f"{b}fusion_attn.fc_v.weight": (d, d), f"{b}fusion_attn.fc_o.weight": (d, d),
                   f"{b}fusion_attn.fc_o.bias": (d,),
                   f"{b}mlp.fc1.weight": (hidden, d), f"{b}mlp.fc1.bias": (hidden,),
                   f"{b}mlp.fc2.weight": (d, hidden), f"{b}mlp.fc2.bias": (d,)}
    channels = [2 * d, d, d, d // 2, d // 2, 1]  # the official Decoder(embed_dim * 2)
    for head in ("pick", "place"):
        for k, (a, c) in enumerate(pairwise(channels)):
            shapes |= {f"decoder_{head}.decoder_net.{2 * k}.weight": (c, a, 1, 1),
                       f"decoder_{head}.decoder_net.{2 * k}.bias": (c,)}
    return {name: torch.randn(shape, generator=g) * 0.05 for name, shape in shapes.items()}


def save(state: dict, path) -> str:
    torch.save({"model": state, "optimizer": {"state": {}, "param_groups": []}}, path)
    return str(path)


def observation(step: int = 1) -> Observation:
    depth = np.full((IMAGE, IMAGE), 1.0, np.float32)
    mask = np.zeros((IMAGE, IMAGE), bool)
    mask[60:160, 60:160] = True
    depth[mask] = 0.995
    goals = tuple(np.where(mask, 0.99 - 0.002 * k, 1.0).astype(np.float32) for k in range(3))
    first = Keyframe(np.zeros((IMAGE, IMAGE, 3), np.uint8), depth, mask, "")
    return Observation(rgb=np.zeros((IMAGE, IMAGE, 3), np.uint8), depth=depth, mask=mask,
                       camera=Camera(), instruction="", task="corner", step_index=step,
                       context=(first,) * step, subgoals=goals)


def load(path):
    return FoldsformerMethod().load_official(path, asdict(CONFIG), seed=0)


def test_official_weights_load_and_act(tmp_path):
    state = official_state()
    policy = load(save(state, tmp_path / "epoch19.pth"))
    action = policy.act(observation())
    u, v = action.right.pick
    assert observation().mask[int(v), int(u)]  # the pick is snapped onto the cloth
    ours = policy.model.state_dict()
    assert len(ours) == len(state)
    pairs = {
        "encoder.patch_embed.proj.weight": "patch_embed.weight",
        "encoder.blocks.1.attn.qkv.weight": "blocks.1.spatial.qkv.weight",
        "encoder.blocks.0.temporal_attn.proj.bias": "blocks.0.temporal.proj.bias",
        "encoder.blocks.1.temporal_fc.weight": "blocks.1.temporal_fc.weight",
        "encoder.blocks.0.fusion_attn.fc_k.weight": "blocks.0.cross.fc_k.weight",
        "encoder.blocks.0.fusion_norm.weight": "blocks.0.cross_norm.weight",
        "encoder.blocks.1.norm2.bias": "blocks.1.mlp_norm.bias",
        "encoder.blocks.1.mlp.fc2.weight": "blocks.1.mlp.3.weight",
        "encoder.norm.weight": "norm.weight",
        "decoder_pick.decoder_net.0.weight": "pick.convs.0.weight",
        "decoder_place.decoder_net.8.bias": "place.convs.4.bias",
    }
    for official, name in pairs.items():
        assert torch.equal(ours[name], state[official]), name
    assert torch.equal(ours["position"][:, 0], state["encoder.pos_embed"])
    assert torch.equal(ours["time"][:, :, 0], state["encoder.time_embed"])


@pytest.mark.parametrize("change, message", [
    (lambda s: s.update({"encoder.blocks.0.attn.qkv.bias": torch.zeros(96)}),
     "unexpected key 'encoder.blocks.0.attn.qkv.bias'"),
    (lambda s: s.pop("decoder_place.decoder_net.8.weight"),
     "missing key for 'place.convs.4.weight'"),
    (lambda s: s.update({"encoder.time_embed": torch.zeros(1, 5, 32)}),
     "key 'encoder.time_embed' has shape"),
])
def test_a_wrong_or_missing_key_is_refused_in_one_line(tmp_path, change, message):
    state = official_state()
    change(state)
    with pytest.raises(OfficialWeightsError, match=message) as error:
        load(save(state, tmp_path / "bad.pth"))
    assert "\n" not in str(error.value)


def test_only_the_official_block_takes_official_weights(tmp_path):
    path = save(official_state(), tmp_path / "epoch19.pth")
    with pytest.raises(OfficialWeightsError, match="block='official'") as error:
        FoldsformerMethod().load_official(path, asdict(replace(CONFIG, block="ours")), 0)
    assert "\n" not in str(error.value)
