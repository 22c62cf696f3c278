"""The BiFold network: output shapes of both variants, the context mask, the decoder."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.bifold.config import PRESETS, BiFoldConfig  # noqa: E402
from baselines.bifold.method import BiFoldMethod  # noqa: E402
from baselines.common.decoder import decoder_channels  # noqa: E402


@pytest.mark.parametrize("frames", [3, 0], ids=["bifold", "bifold_no_context"])
def test_forward_shapes(bf, frames):
    """(B, 2, H, W) logits at the observation's size, from the tiny preset itself (the
    bundled MiniLM text tower) and a 64 px tower with 16 px patches."""
    model = build_model(PRESETS["tiny"], frames, 0).eval()
    assert model.context_frames == frames
    assert model.frame_pos.shape[:2] == (frames + 1, 16)  # time slots x 4 x 4 patches
    b = 2
    valid = torch.tensor([[False, True, True], [True, True, True]])[:, :frames]
    with torch.no_grad():
        out = model(bf.rgb_batch(b, 0), bf.INSTRUCTIONS, bf.context_batch(b, frames, 1),
                    valid)
        assert out.shape == (b, 2, bf.IMAGE, bf.IMAGE)
        assert torch.isfinite(out).all()
        # another observation size comes back at its own size
        small = model(bf.rgb_batch(b, 0)[..., :96, :128], bf.INSTRUCTIONS,
                      bf.context_batch(b, frames, 1)[..., :96, :128], valid)
        assert small.shape == (b, 2, 96, 128)


def build_model(config, context_frames, seed):
    return BiFoldMethod().new_model(config, context_frames, seed)


def test_the_context_variant_refuses_a_missing_context(bf):
    model = build_model(bf.tiny(), 3, 0).eval()
    with pytest.raises(ValueError, match="3 context frames"):
        model(bf.rgb_batch(1, 0), bf.INSTRUCTIONS[:1])


@pytest.fixture(scope="module")
def two_layer_model(bf):
    """Two fusion layers, so a padded slot would also leak through a second layer's keys;
    every context slot is encoded (no skipping), so only the attention mask can hide
    one."""
    model = build_model(bf.tiny(fusion_layers=2), 3, 0).eval()
    model.skip_padded_frames = False
    return model


def _run(model, rgb, instructions, ctx, valid):
    with torch.no_grad():
        return model(rgb, instructions, ctx, valid)


def test_padded_context_slots_are_hidden_by_the_mask(bf, two_layer_model):
    model = two_layer_model
    rgb, ctx = bf.rgb_batch(2, 0), bf.context_batch(2, 3, 1)
    valid = torch.tensor([[False, False, True], [False, True, True]])
    base = _run(model, rgb, bf.INSTRUCTIONS, ctx, valid)
    other = bf.context_batch(2, 3, 2)
    changed = ctx.clone()
    changed[0, :2] = other[0, :2]  # sample 0's two padded slots
    changed[1, 0] = other[1, 0]  # sample 1's padded slot
    assert torch.equal(_run(model, rgb, bf.INSTRUCTIONS, changed, valid), base)
    # also with every slot padded
    none = torch.zeros(2, 3, dtype=torch.bool)
    empty = _run(model, rgb, bf.INSTRUCTIONS, ctx, none)
    assert torch.equal(_run(model, rgb, bf.INSTRUCTIONS, other, none), empty)
    # and skipping the padded slots' encoding (the default) changes nothing
    model.skip_padded_frames = True
    try:
        assert torch.allclose(_run(model, rgb, bf.INSTRUCTIONS, changed, valid), base,
                              atol=1e-5)
    finally:
        model.skip_padded_frames = False


def test_filled_context_slots_do_reach_the_output(bf, two_layer_model):
    """The check above can fail: the same pixel change in a filled slot moves the output
    of that sample (and of no other)."""
    model = two_layer_model
    rgb, ctx = bf.rgb_batch(2, 0), bf.context_batch(2, 3, 1)
    valid = torch.tensor([[False, False, True], [False, True, True]])
    base = _run(model, rgb, bf.INSTRUCTIONS, ctx, valid)
    changed = ctx.clone()
    changed[0, 2] = bf.context_batch(2, 3, 2)[0, 2]  # sample 0's one filled slot
    out = _run(model, rgb, bf.INSTRUCTIONS, changed, valid)
    assert (out[0] - base[0]).abs().max() > 1e-4
    assert torch.equal(out[1], base[1])
    # a padded slot's change shows as soon as the mask calls it filled
    changed = ctx.clone()
    changed[0, 0] = bf.context_batch(2, 3, 2)[0, 0]
    full = torch.ones(2, 3, dtype=torch.bool)
    assert (_run(model, rgb, bf.INSTRUCTIONS, changed, full)[0]
            - _run(model, rgb, bf.INSTRUCTIONS, ctx, full)[0]).abs().max() > 1e-4


def test_the_instruction_reaches_the_output(bf, two_layer_model):
    rgb, ctx = bf.rgb_batch(1, 0), bf.context_batch(1, 3, 1)
    valid = torch.ones(1, 3, dtype=torch.bool)
    a = _run(two_layer_model, rgb, bf.INSTRUCTIONS[:1], ctx, valid)
    b = _run(two_layer_model, rgb, bf.INSTRUCTIONS[1:], ctx, valid)
    assert (a - b).abs().max() > 1e-4


def test_the_decoder_is_the_papers_head_for_16_px_patches():
    """768-384-384-192-192-1: five 1x1 convolutions, channels halved every two layers."""
    assert decoder_channels(768, 16) == [768, 384, 384, 192, 192, 1]
    assert decoder_channels(32, 16) == [32, 16, 16, 8, 8, 1]
    with pytest.raises(ValueError, match="power-of-two"):
        decoder_channels(768, 14)


def test_presets_are_valid_and_paper_is_the_published_model():
    paper = PRESETS["paper"]
    assert (paper.fusion_layers, paper.fusion_heads, paper.mlp_ratio) == (8, 16, 4.0)
    assert (paper.lora_rank, paper.lora_alpha, paper.lora_dropout) == (8, 32, 0.01)
    assert (paper.vision_train, paper.text_train) == ("lora", "lora")
    assert paper.sigma_px == 5.0
    assert set(PRESETS) == {"tiny", "small", "paper"}
    with pytest.raises(ValueError, match="vision_train must be one of"):
        BiFoldConfig(vision_train="partial")
