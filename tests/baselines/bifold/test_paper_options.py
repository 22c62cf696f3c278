"""The options that make `paper` the official computation (baselines/bifold/config.py,
docs/bifold.md "Against the official code"): each one's official value does what the
official code does, and each default keeps what `small` and `tiny` computed before."""

from __future__ import annotations

from dataclasses import asdict, fields

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")
pytest.importorskip("peft")

from baselines.bifold.config import CHOICES, PRESETS, BiFoldConfig, offline_paper  # noqa: E402

OFFICIAL_FUSION = {"fusion_block": "official", "fusion_norm": False, "token_types": True,
                   "frame_class_tokens": "every_frame", "token_init": "randn",
                   "frame_positions": "context", "context_mask": "queries",
                   "mask_text_padding": False, "decoder_activation": "none"}


def test_paper_sets_every_official_value_and_the_cpu_presets_none():
    paper = PRESETS["paper"]
    for name, valid in CHOICES.items():
        assert getattr(paper, name) == valid[1], name
        for preset in ("small", "tiny"):
            assert getattr(PRESETS[preset], name) == valid[0], (preset, name)
    assert (paper.precision, paper.val_fraction, paper.fusion_dropout) == ("fp32", 0.0, 0.0)
    assert (paper.batch_size, paper.lr, paper.epochs, paper.weight_decay) == (2, 1e-4, 100, 0)
    assert not paper.fusion_norm and paper.token_types and not paper.mask_text_padding
    defaults = {f.name: f.default for f in fields(BiFoldConfig)}
    for name in ("fusion_norm", "token_types", "mask_text_padding", *CHOICES):
        assert name in BiFoldConfig.later_options
        assert getattr(PRESETS["small"], name) == defaults[name]


def test_offline_paper_is_paper_with_towers_built_from_siglip_base_configs():
    offline = offline_paper()
    changed = {k for k, v in asdict(offline).items() if asdict(PRESETS["paper"])[k] != v}
    assert changed == {"vision_model", "text_model", "text_tokenizer"}
    assert offline.vision_config == {} and offline.text_config == {}


def test_query_mask_leaves_padded_slots_visible_as_keys(bf):
    """The official mask (context_mask "queries") hides a padded slot's query rows only,
    so what the padded frame holds still reaches the current frame's tokens; "keys"
    hides it completely."""
    from baselines.bifold.model import BiFoldModel

    rgb, ctx = bf.rgb_batch(1, 0), bf.context_batch(1, 3, 1)
    other = ctx.clone()
    other[:, 2] = 255 - other[:, 2]  # change the padded slot only
    valid = torch.tensor([[True, True, False]])
    for mask, visible in (("queries", True), ("keys", False)):
        torch.manual_seed(0)
        config = bf.tiny(**{**OFFICIAL_FUSION, "context_mask": mask})
        model = BiFoldModel(config, 3).eval()
        model.skip_padded_frames = False
        with torch.no_grad():
            a = model(rgb, ["fold"], ctx, valid)
            b = model(rgb, ["fold"], other, valid)
        assert (not torch.allclose(a, b)) == visible, mask


def test_official_fusion_layout(bf):
    from baselines.bifold.model import BiFoldModel

    config = bf.tiny(**OFFICIAL_FUSION)
    model = BiFoldModel(config, 3)
    names = set(model.state_dict())
    assert "fusion.layers.0.attn.qkv.weight" in names
    assert "fusion.layers.0.attn.qkv.bias" not in names  # bias-free q/k/v
    assert not any(n.startswith("norm.") for n in names)  # no final LayerNorm
    patches = model.patches
    assert model.frame_pos.shape == (1, 3 * (patches + 1), model.width)
    assert model.token_types.weight.shape == (2, model.width)
    logits = model(bf.rgb_batch(2, 0), ["a", "b"], bf.context_batch(2, 3, 1),
                   torch.tensor([[True, False, False], [True, True, True]]))
    assert logits.shape == (2, 2, bf.IMAGE, bf.IMAGE)
    with pytest.raises(ValueError, match="context_mask 'queries' needs fusion_block"):
        bf.tiny(context_mask="queries")


def test_decoder_without_activation_is_affine():
    from baselines.common.decoder import HeatmapDecoder

    torch.manual_seed(0)
    decoder = HeatmapDecoder(16, 16, activation="none")
    x, y, zero = torch.randn(1, 4, 16), torch.randn(1, 4, 16), torch.zeros(1, 4, 16)
    d0 = decoder(zero, (64, 64))
    lhs = decoder(x + y, (64, 64)) - d0
    assert torch.allclose(lhs, decoder(x, (64, 64)) - d0 + decoder(y, (64, 64)) - d0,
                          atol=1e-5)
    with pytest.raises(ValueError, match="decoder activation must be one of relu, none"):
        HeatmapDecoder(16, 16, activation="gelu")


def test_official_loss_is_the_sum_of_the_maps_bceloss(bf):
    from baselines.bifold.loss import map_losses

    torch.manual_seed(0)
    logits = torch.randn(2, 2, 8, 8) * 3
    target = torch.rand(2, 2, 8, 8)
    ours = map_losses(logits, target, bf.tiny())
    summed = map_losses(logits, target, bf.tiny(loss_maps="sum"))
    official = map_losses(logits, target, bf.tiny(loss_maps="sum", loss_input="sigmoid"))
    assert torch.allclose(summed, 2 * ours)
    assert torch.allclose(official, summed, atol=1e-5)  # equal where nothing saturates
    # a saturated pixel: BCELoss clamps its log at -100 and gives it no gradient
    wrong = torch.full((1, 2, 1, 1), 40.0, requires_grad=True)
    loss = map_losses(wrong, torch.zeros(1, 2, 1, 1), bf.tiny(loss_maps="sum",
                                                             loss_input="sigmoid"))
    loss.backward()
    assert loss.item() == pytest.approx(200.0) and wrong.grad.abs().max() == 0


def test_official_inputs_grey_background_and_context_padded_at_the_end(bf):
    from baselines.bifold.inputs import GREY, WHITE, observation_inputs

    obs = bf.observation("fold", context=2)
    config = bf.tiny(background="grey", context_pad="end")
    rgb, ctx, valid = observation_inputs([obs], 3, config)
    assert valid.tolist() == [[True, True, False]]
    assert bool((ctx[0, 2] == WHITE).all())
    off = torch.from_numpy(~obs.mask)
    assert bool((rgb[0][:, off] == GREY).all())
    assert torch.equal(rgb[0][:, ~off], torch.from_numpy(obs.rgb).permute(2, 0, 1)[:, ~off])
    assert torch.equal(ctx[0, 1][:, ~off], torch.from_numpy(obs.context[1].rgb)
                       .permute(2, 0, 1)[:, ~off])
    rgb0, ctx0, valid0 = observation_inputs([obs], 3)  # the default layout
    assert valid0.tolist() == [[False, True, True]] and bool((ctx0[0, 0] == 0).all())
    assert torch.equal(rgb0[0], torch.from_numpy(obs.rgb).permute(2, 0, 1))


def _demo_dataset(path):
    from harness.data import DatasetWriter, DemoDataset, DemoEpisode, DemoStep

    rng = np.random.default_rng(0)
    size = 64

    def frame():
        mask = np.zeros((size, size), bool)
        mask[16:48, 16:48] = True
        return (rng.integers(0, 200, (size, size, 3), dtype=np.uint8),
                np.ones((size, size), np.float32), mask)

    steps = []
    for k in range(3):
        rgb, depth, mask = frame()
        steps.append(DemoStep.one_arm(
            "right", (20.5, 30.5), (40.5, 30.5), np.zeros(3), np.ones(3),
            instruction=f"step {k}", subtask=f"s{k}", index=k, training=True, rgb=rgb,
            depth=depth, mask=mask, positions_before=np.zeros((4, 3)),
            positions_after=np.ones((4, 3))))
    rgb, depth, mask = frame()
    with DatasetWriter(path, {"task": "corner"}, {}) as writer:
        writer.add_episode(DemoEpisode(task="corner", subtask="s", split="train", seed=0,
                                       camera={"width": size, "height": size},
                                       steps=tuple(steps), final_rgb=rgb,
                                       final_depth=depth, final_mask=mask))
    return DemoDataset(path)


def test_official_samples_paint_pad_and_rotate_labels_the_other_way(bf, tmp_path):
    from baselines.bifold.data import BiFoldSamples, samples
    from baselines.bifold.inputs import GREY, WHITE
    from baselines.common.augment import transform_points
    from baselines.common.data import DemoTorchDataset

    base = DemoTorchDataset(_demo_dataset(tmp_path / "demos"), context_frames=3,
                            augment=True, val_fraction=0.0)
    assert samples(base, bf.tiny()) is base  # the default: the shared samples as they are
    plain = BiFoldSamples(base, bf.tiny(background="grey", context_pad="end"))
    plain.base.augment = False
    sample = plain[1]  # step 1: one context frame
    assert sample["context_valid"].tolist() == [True, False, False]
    assert bool((sample["context_rgb"][1:] == WHITE).all())
    assert bool((sample["rgb"][:, ~sample["mask"]] == GREY).all())
    plain.base.augment = True
    for labels in ("reversed", "with_image"):
        view = BiFoldSamples(base, bf.tiny(augment_draw="official", augment_labels=labels))
        drawn = view._draw(0, np.array([[20.5, 30.5], [40.5, 30.5]]), 64, 64)
        assert drawn is not None
        angle, label_angle, shift = drawn
        assert label_angle == (-angle if labels == "reversed" else angle)
        assert -6 < -angle <= 5 and all(-5 <= s < 6 for s in shift)
        moved = view[0]["pick_px"][1].numpy()
        expect = transform_points(np.array([20.5, 30.5]), label_angle, shift, 64, 64)
        assert np.allclose(moved, expect, atol=1e-4)


def test_the_official_configuration_trains_and_acts(bf, tmp_path):
    """One epoch of the reduced `paper` architecture through the shared trainer (fp32,
    batch 2, the official samples) and one action of the trained policy."""
    from baselines.bifold.method import BiFoldMethod

    config = bf.official.official_config(epochs=1)
    policy = BiFoldMethod().train(_demo_dataset(tmp_path / "demos"), asdict(config),
                                  tmp_path / "run", seed=0)
    action = policy.act(bf.observation(bf.INSTRUCTIONS[0], context=2))
    assert action.right is not None and action.left is None
