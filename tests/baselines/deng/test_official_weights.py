"""Weights saved by the official code (github dengyh16code/language_deformable, train.py:
{"model": GraphDepth.state_dict(), "optimizer": ...}) load into our `paper` model: a state
dict the test writes under the official names (read from Model/model.py, Model/vcd.py and
Model/CLIP/model.py) at reduced widths, converted by baselines/deng/official.py."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
import torch

from baselines.common.official_weights import OfficialWeightsError
from baselines.deng.config import PRESETS, offline_paper
from baselines.deng.method import DengMethod

WIDTH, TEXT_LEN, GNN, IMAGE, PATCH, FF, TEXT_FF = 32, 16, 16, 64, 16, 128, 64
TEXT = {"hidden_size": WIDTH, "num_hidden_layers": 1, "num_attention_heads": 2,
        "intermediate_size": TEXT_FF, "max_position_embeddings": TEXT_LEN}


def reduced_paper():
    """`paper` (through offline_paper: no download) at small widths, official names."""
    return replace(offline_paper(), text_config=TEXT, text_max_length=TEXT_LEN,
                   gnn_dim=GNN, gnn_blocks=1, image_size=IMAGE, fusion_dim=WIDTH,
                   fusion_layers=1, fusion_heads=2, num_points=50)


def mlp(prefix: str, inputs: int) -> dict[str, tuple[int, ...]]:
    """VCD's three-layer MLP (Linear, ReLU, Linear, ReLU, Linear) under `prefix`.model."""
    shapes = {}
    for i, fan_in in zip((0, 2, 4), (inputs, GNN, GNN), strict=True):
        shapes[f"{prefix}.model.{i}.weight"] = (GNN, fan_in)
        shapes[f"{prefix}.model.{i}.bias"] = (GNN,)
    return shapes


def official_shapes() -> dict[str, tuple[int, ...]]:
    """GraphDepth's state_dict names and shapes at the reduced widths."""
    gnn = "graph_encoder.dyn_models."
    block = "clip_encoder.transformer.resblocks.0."
    fusion = "transformer_encoder.layers.0."
    shapes: dict[str, tuple[int, ...]] = {
        "image_pos_embedding": (1, (IMAGE // PATCH) ** 2 + 1, WIDTH),
        "image_token": (1, 1, WIDTH),
        "image_to_patch_embedding.1.weight": (WIDTH, PATCH * PATCH),
        "image_to_patch_embedding.1.bias": (WIDTH,),
        "text_token": (1, 1, WIDTH),
        "text_pos_embedding": (1, TEXT_LEN + 1, WIDTH),
        "clip_encoder.positional_embedding": (TEXT_LEN, WIDTH),
        "clip_encoder.text_projection": (WIDTH, 2 * WIDTH),
        "clip_encoder.logit_scale": (),
        "clip_encoder.visual.conv1.weight": (8, 3, 3, 3),
        "clip_encoder.visual.attnpool.c_proj.bias": (2 * WIDTH,),
        "clip_encoder.token_embedding.weight": (49408, WIDTH),
        f"{block}attn.in_proj_weight": (3 * WIDTH, WIDTH),
        f"{block}attn.in_proj_bias": (3 * WIDTH,),
        f"{block}attn.out_proj.weight": (WIDTH, WIDTH),
        f"{block}attn.out_proj.bias": (WIDTH,),
        f"{block}ln_1.weight": (WIDTH,), f"{block}ln_1.bias": (WIDTH,),
        f"{block}mlp.c_fc.weight": (TEXT_FF, WIDTH), f"{block}mlp.c_fc.bias": (TEXT_FF,),
        f"{block}mlp.c_proj.weight": (WIDTH, TEXT_FF), f"{block}mlp.c_proj.bias": (WIDTH,),
        f"{block}ln_2.weight": (WIDTH,), f"{block}ln_2.bias": (WIDTH,),
        "clip_encoder.ln_final.weight": (WIDTH,), "clip_encoder.ln_final.bias": (WIDTH,),
        **mlp(f"{gnn}encoder.node_encoder", 3), **mlp(f"{gnn}encoder.edge_encoder", 4),
        **mlp(f"{gnn}processor.gns.0.model.edge_model", 4 * GNN),
        **mlp(f"{gnn}processor.gns.0.model.node_model", 3 * GNN),
        **mlp(f"{gnn}processor.gns.0.model.global_model", 3 * GNN),
        "graph_project.weight": (WIDTH, GNN), "graph_project.bias": (WIDTH,),
        "graph_token": (1, 1, WIDTH),
        "token_type_embeddings.weight": (3, WIDTH),
        f"{fusion}0.norm.weight": (WIDTH,), f"{fusion}0.norm.bias": (WIDTH,),
        f"{fusion}0.fn.to_qkv.weight": (3 * WIDTH, WIDTH),
        f"{fusion}0.fn.to_out.0.weight": (WIDTH, WIDTH), f"{fusion}0.fn.to_out.0.bias": (WIDTH,),
        f"{fusion}1.norm.weight": (WIDTH,), f"{fusion}1.norm.bias": (WIDTH,),
        f"{fusion}1.fn.net.0.weight": (FF, WIDTH), f"{fusion}1.fn.net.0.bias": (FF,),
        f"{fusion}1.fn.net.3.weight": (WIDTH, FF), f"{fusion}1.fn.net.3.bias": (WIDTH,),
        "pick_decoder.0.weight": (WIDTH,), "pick_decoder.0.bias": (WIDTH,),
        "pick_decoder.1.weight": (1, WIDTH), "pick_decoder.1.bias": (1,),
    }
    channels = [WIDTH, WIDTH // 2, WIDTH // 2, WIDTH // 4, WIDTH // 4, 1]
    for i in range(5):
        shapes[f"place_decoder.decoder_net.{2 * i}.weight"] = (channels[i + 1], channels[i], 1, 1)
        shapes[f"place_decoder.decoder_net.{2 * i}.bias"] = (channels[i + 1],)
    return shapes


def official_state(seed: int = 3) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    return {name: torch.randn(shape, generator=generator).half()
            if name.startswith("clip_encoder.") else torch.randn(shape, generator=generator)
            for name, shape in official_shapes().items()}  # clip.load's CLIP is float16


def save(state: dict[str, torch.Tensor], path) -> None:
    """As train.py saves: the weights under "model", beside the optimiser's state."""
    torch.save({"model": state, "optimizer": {"state": {}, "param_groups": [{"lr": 1e-4}]}},
               path)


def load(state, tmp_path, config=None):
    path = tmp_path / "epoch99.pth"
    save(state, path)
    from dataclasses import asdict

    return DengMethod().load_official(path, asdict(config or reduced_paper()), seed=0)


def test_official_weights_land_and_act(dg, tmp_path):
    state = official_state()
    policy = load(state, tmp_path)
    model = policy.model
    tokens = torch.cat([state[n].reshape(1, -1) for n in ("text_token", "image_token",
                                                          "graph_token")])
    assert torch.equal(model.class_tokens, tokens)
    assert torch.equal(model.text_pos, state["text_pos_embedding"])
    assert torch.equal(model.fusion.layers[0].to_qkv.weight,
                       state["transformer_encoder.layers.0.0.fn.to_qkv.weight"])
    assert torch.equal(model.place[0].convs[4].weight, state["place_decoder.decoder_net.8.weight"])
    assert torch.equal(model.gnn.blocks[0].global_model.mlp[2].weight, state[
        "graph_encoder.dyn_models.processor.gns.0.model.global_model.model.2.weight"])
    attention = model.text.tower.get_submodule(
        "text_model.encoder.layers.0.self_attn" if hasattr(model.text.tower, "text_model")
        else "encoder.layers.0.self_attn")
    fused = state["clip_encoder.transformer.resblocks.0.attn.in_proj_weight"].float()
    for part, chunk in zip("qkv", fused.chunk(3), strict=True):
        assert torch.equal(getattr(attention, f"{part}_proj").weight, chunk)
    # the patch Linear over (p1 p2 c) patches and our convolution are one function
    image = torch.randn(1, 1, IMAGE, IMAGE)
    g = IMAGE // PATCH
    patches = image.reshape(1, 1, g, PATCH, g, PATCH).permute(0, 2, 4, 3, 5, 1).reshape(
        1, g * g, PATCH * PATCH)
    linear = patches @ state["image_to_patch_embedding.1.weight"].T + \
        state["image_to_patch_embedding.1.bias"]
    ours = model.patch_embed(image).flatten(2).transpose(1, 2)
    assert torch.allclose(ours, linear, atol=1e-4)
    assert not any(p.requires_grad for p in model.gnn.parameters())
    depth, mask = dg.square_cloth(40)
    action = policy.act(dg.observation(depth, mask))
    (arm,) = action.arms().values()
    assert np.all(np.isfinite([*arm.pick, *arm.place]))


def test_a_wrong_key_is_refused_in_one_line(tmp_path):
    state = official_state()
    state["transformer_encoder.layers.0.0.fn.to_q.weight"] = torch.zeros(WIDTH, WIDTH)
    with pytest.raises(OfficialWeightsError,
                       match=re.escape("unexpected key 'transformer_encoder.layers.0.0.fn."
                                       "to_q.weight'")) as error:
        load(state, tmp_path)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("key, message", [
    ("pick_decoder.1.weight", "missing key for 'pick.0.1.weight'"),
    ("graph_token", "missing key 'graph_token'"),
    ("clip_encoder.ln_final.bias", "missing key for 'text.tower.*final_layer_norm.bias'"),
])
def test_a_missing_key_is_refused_in_one_line(tmp_path, key, message):
    state = official_state()
    del state[key]
    with pytest.raises(OfficialWeightsError,
                       match=re.escape(message).replace(r"\.\*", ".*")) as error:
        load(state, tmp_path)
    assert "\n" not in str(error.value)


def test_a_config_of_another_layout_is_refused(tmp_path):
    with pytest.raises(OfficialWeightsError, match="fusion_block='vit'"):
        load(official_state(), tmp_path, replace(reduced_paper(), fusion_block="torch"))


def test_vcds_encoder_file_loads_as_the_pretrained_graph_encoder(dg, tmp_path):
    """train/vsbl_edge_best.pth: {"encoder": ..., "processor": ..., "decoder": ...}."""
    gnn = "graph_encoder.dyn_models."
    state = official_state()
    vcd = {"encoder": {}, "processor": {}, "decoder": {"model.0.weight": torch.zeros(1, 1)}}
    for name, tensor in state.items():
        if name.startswith(gnn):
            part, rest = name[len(gnn):].split(".", 1)
            vcd[part][rest] = tensor
    path = tmp_path / "vsbl_edge_best.pth"
    torch.save(vcd, path)
    config = replace(reduced_paper(), graph_encoder="pretrained", graph_encoder_path=str(path))
    model = dg.build_model(config, 0)
    assert torch.equal(model.gnn.node_encoder[0].weight,
                       state[f"{gnn}encoder.node_encoder.model.0.weight"])
    assert not any(p.requires_grad for p in model.gnn.parameters())


def test_paper_needs_the_graph_encoder_file_only_to_train(dg):
    assert PRESETS["paper"].graph_encoder == "pretrained"
    with pytest.raises(FileNotFoundError, match="graph_encoder_path"):
        dg.build_model(replace(reduced_paper(), graph_encoder="pretrained"), 0)
