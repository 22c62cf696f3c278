"""Loading SigLIP from a local directory with no network, the way a user points BiFold at
real weights (`--method-config '{"vision_model": DIR, "text_model": DIR, ...}'`), with
LoRA on the attention query and value projections."""

from __future__ import annotations

import warnings
from collections import Counter

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")
pytest.importorskip("peft")

from baselines.bifold.config import BiFoldConfig  # noqa: E402
from baselines.bifold.loss import loss_function  # noqa: E402
from harness.methods.config import resolve_config  # noqa: E402
from harness.methods.registry import get_method  # noqa: E402

OWN = ("text_token", "image_token", "frame_pos", "vision_proj.", "text_proj.", "fusion.",
       "norm.", "pick.", "place.")  # the method's own parameters, all trained


def _lora_config(directory) -> dict:
    overrides = {"vision_model": str(directory), "text_model": str(directory),
                 "vision_train": "lora", "text_train": "lora"}
    return resolve_config(get_method("bifold"), "tiny", overrides)


def test_siglip_loads_from_a_local_directory_offline_with_lora(siglip_dir, offline, bf,
                                                                tmp_path):
    from peft.tuners.lora import LoraLayer
    from transformers import SiglipTextModel, SiglipTokenizer, SiglipVisionModel

    directory, saved = siglip_dir
    with warnings.catch_warnings():
        # pretrained towers: no "LoRA on random weights" warning
        warnings.filterwarnings("error", message="LoRA on a randomly initialised")
        policy = get_method("bifold").build(_lora_config(directory), seed=0)
    model = policy.model
    assert isinstance(model.vision, SiglipVisionModel)
    assert isinstance(model.text.tower, SiglipTextModel)
    assert isinstance(model.text.tokenizer, SiglipTokenizer)  # the directory's own
    assert not model.text.frozen

    # the weights are the directory's, not a fresh initialisation
    vision = model.vision.state_dict()
    for key in ("embeddings.patch_embedding.weight", "post_layernorm.weight",
                "encoder.layers.1.mlp.fc1.weight"):
        assert torch.equal(vision[key], saved[f"vision_model.{key}"]), key
    assert torch.equal(vision["encoder.layers.0.self_attn.q_proj.base_layer.weight"],
                       saved["vision_model.encoder.layers.0.self_attn.q_proj.weight"])
    text = model.text.tower.state_dict()
    assert torch.equal(text["embeddings.token_embedding.weight"],
                       saved["text_model.embeddings.token_embedding.weight"])

    # peft's LoRA layers, rank 8, alpha 32, dropout 0.01, on q_proj and v_proj only
    for tower in (model.vision, model.text.tower):
        adapted = Counter()
        for name, module in tower.named_modules():
            if isinstance(module, LoraLayer):
                adapted[name.rsplit(".", 1)[-1]] += 1
                assert module.r["default"] == 8
                assert module.lora_alpha["default"] == 32
                assert module.lora_dropout["default"].p == pytest.approx(0.01)
        assert adapted == {"q_proj": bf.LORA_LAYERS, "v_proj": bf.LORA_LAYERS}

    # trainable: the LoRA matrices and the method's own parameters, nothing else
    trainable = [n for n, p in model.named_parameters() if p.requires_grad]
    frozen = [n for n, p in model.named_parameters() if not p.requires_grad]
    assert all("lora_" in n or n.startswith(OWN) for n in trainable), trainable
    assert sum("lora_" in n and n.startswith("vision.") for n in trainable) == \
        4 * bf.LORA_LAYERS
    assert sum("lora_" in n and n.startswith("text.tower.") for n in trainable) == \
        4 * bf.LORA_LAYERS
    assert any(n.startswith(OWN) for n in trainable)
    assert all(n.startswith(("vision.", "text.tower.")) for n in frozen)
    assert not any("lora_" in n for n in frozen)

    # a training step moves the adapters (both towers) and not the base weights
    model.train()
    batch = bf.training_batch(2, 3, seed=4)
    loss = loss_function(BiFoldConfig(**_lora_config(directory)))
    base_q = model.vision.state_dict()["encoder.layers.0.self_attn.q_proj.base_layer.weight"]
    base_q = base_q.clone()
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-2)
    for _ in range(2):  # lora_B starts at zero: the second step reaches lora_A too
        optimizer.zero_grad()
        loss(model, batch).backward()
        optimizer.step()
    state = model.state_dict()
    assert state["vision.encoder.layers.0.self_attn.q_proj.lora_B.default.weight"].abs().sum() > 0
    assert state["text.tower.encoder.layers.1.self_attn.v_proj.lora_B.default.weight"
                 ].abs().sum() > 0
    assert torch.equal(state["vision.encoder.layers.0.self_attn.q_proj.base_layer.weight"],
                       base_q)

    # and the checkpoint restores the adapted model, still offline, from the same directory
    model.eval()
    obs = bf.observation("Fold the bottom right corner onto the top left one.")
    before = bf.logits_of(policy, obs)
    policy.save(tmp_path)
    again = bf.load_policy(tmp_path)
    assert torch.equal(bf.logits_of(again, obs), before)
