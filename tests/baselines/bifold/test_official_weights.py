"""Weights saved by the BiFold official code, brought into our `paper` model: a file the
test writes under the official names and shapes (official_state.py) loads through
`BiFoldMethod().load_official`, every tensor lands where the mapping says, the policy
acts, and a file with a key too many or too few is refused in one line naming it."""

from __future__ import annotations

import re
from dataclasses import asdict

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")
pytest.importorskip("peft")

from baselines.common.official_weights import OfficialWeightsError  # noqa: E402


def _method(context_frames: int):
    from baselines.bifold.method import BiFoldMethod, BiFoldNoContextMethod

    return BiFoldMethod() if context_frames else BiFoldNoContextMethod()


@pytest.mark.parametrize("frames", [3, 0])
def test_official_checkpoint_loads_and_acts(bf, tmp_path, frames):
    from baselines.bifold.official import official_names

    config = bf.official.official_config()
    path = tmp_path / "last.pth"
    state = bf.official.write_official_checkpoint(path, config, context_frames=frames)
    policy = _method(frames).load_official(path, asdict(config), seed=0)
    ours = policy.model.state_dict()
    names = official_names(config, policy.model)
    checked = 0
    for official, tensor in state.items():
        if names.dropped(official):
            continue
        assert torch.equal(ours[names.ours(official)], tensor), official
        checked += 1
    assert checked == len(ours)  # every weight of ours came from the file
    # a few by hand, from reading the official code
    assert torch.equal(ours["fusion.layers.1.attn.qkv.weight"], state[
        "pick_place.fusion.transformer_encoder.layers.1.0.fn.to_qkv.weight"])
    assert torch.equal(ours["place.convs.2.weight"],
                       state["pick_place.place_decoder.decoder_net.4.weight"])
    assert torch.equal(ours["token_types.weight"],
                       state["pick_place.fusion.token_type_embeddings.weight"])
    lora = [k for k in state if "vision_model" in k and "q_proj.lora_A.siglip_adapter" in k]
    assert lora and torch.equal(ours[names.ours(lora[0])], state[lora[0]])
    if frames:
        assert torch.equal(ours["frame_pos"], state["context_pos_embedding"])
    action = policy.act(bf.observation(bf.INSTRUCTIONS[0], context=frames))
    (u, v), mask = action.right.pick, bf.observation(bf.INSTRUCTIONS[0]).mask
    assert 0 <= u < bf.IMAGE and 0 <= v < bf.IMAGE and mask[int(v), int(u)]


def _refusal(bf, tmp_path, edit) -> str:
    config = bf.official.official_config()
    state = bf.official.official_state_dict(config)
    edit(state)
    path = tmp_path / "edited.pth"
    torch.save({"model": state}, path)
    with pytest.raises(OfficialWeightsError) as error:
        _method(3).load_official(path, asdict(config), seed=0)
    message = str(error.value)
    assert "\n" not in message
    return message


def test_an_unexpected_key_is_refused_by_name(bf, tmp_path):
    key = "pick_place.left_pick_decoder.decoder_net.0.weight"  # the bimanual model's
    message = _refusal(bf, tmp_path, lambda s: s.__setitem__(key, torch.zeros(16, 32, 1, 1)))
    assert re.search(rf"unexpected key '{re.escape(key)}'", message)


def test_a_missing_key_is_refused_by_name(bf, tmp_path):
    message = _refusal(bf, tmp_path,
                       lambda s: s.pop("pick_place.fusion.token_type_embeddings.weight"))
    assert "missing key for 'token_types.weight'" in message


def test_a_wrong_shape_is_refused_by_name(bf, tmp_path):
    key = "context_pos_embedding"
    message = _refusal(bf, tmp_path, lambda s: s.__setitem__(key, torch.zeros(1, 4, 32)))
    assert key in message and "shape" in message


def test_numpy_random_states_beside_the_weights_are_read(bf, tmp_path):
    """The official trainer saves numpy's random state in the same file: reading it must
    not refuse the file (torch's restricted unpickler allows numpy arrays here)."""
    from baselines.common.official_weights import read_state_dict

    path = tmp_path / "last.pth"
    torch.save({"random_states": (np.random.get_state(),), "model": {"w": torch.ones(2)}},
               path)
    assert set(read_state_dict(path)) == {"w"}


def test_an_older_peft_layout_of_the_adapted_layers_loads(bf, tmp_path):
    """peft before 0.7 saved an adapted projection's own weights as `q_proj.weight`, not
    `q_proj.base_layer.weight`: both layouts load."""
    config = bf.official.official_config()
    state = bf.official.official_state_dict(config)
    old = {k.replace(".base_layer.", "."): v for k, v in state.items()}
    path = tmp_path / "old.pth"
    torch.save({"model": old}, path)
    policy = _method(3).load_official(path, asdict(config), seed=0)
    key = next(k for k in state if "vision_model" in k and "q_proj.base_layer.weight" in k)
    from baselines.bifold.official import official_names

    ours = official_names(config, policy.model).ours(key)
    assert torch.equal(policy.model.state_dict()[ours], state[key])
