"""The `paper` preset's official options (docs/foldsformer.md, "Against the official code"):
each at the official value in `paper` and at ours by default, the official inputs (masked
depth, the stretched layout with the episode's first frame), the official block's token
layout, initialisation and linear decoders, and the full-size model built offline."""

from __future__ import annotations

from dataclasses import asdict, fields, replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.foldsformer.config import (  # noqa: E402
    OFFICIAL_CAMERA_M,
    OFFICIAL_DEPTH_QUANTUM_M,
    PRESETS,
    FoldsformerConfig,
    offline_paper,
)
from baselines.foldsformer.inputs import (  # noqa: E402
    config_frames,
    masked_depth,
    start_frame,
    stretched,
)
from baselines.foldsformer.method import FoldsformerMethod  # noqa: E402
from baselines.foldsformer.official_block import OfficialBlock  # noqa: E402
from harness.camera import Camera  # noqa: E402
from harness.types import Keyframe, Observation  # noqa: E402

OFFICIAL = {"frame_value": "masked_depth", "depth_camera_m": OFFICIAL_CAMERA_M,
            "depth_quantum_m": OFFICIAL_DEPTH_QUANTUM_M, "subgoal_layout": "official",
            "augment_frames": "current", "block": "official", "token_layout": "official",
            "fusion_scale": "width", "weight_init": "official", "decoder_activation": "none",
            "target_centre": "pixel", "precision": "fp32"}
SMALL_PAPER = replace(PRESETS["paper"], image_size=64, width=32, layers=2, heads=4)


def test_paper_sets_every_official_option_and_the_defaults_are_ours():
    paper = PRESETS["paper"]
    assert {name: getattr(paper, name) for name in OFFICIAL} == OFFICIAL
    default = FoldsformerConfig()
    for name in ("tiny", "small"):
        for option in OFFICIAL:
            assert getattr(PRESETS[name], option) == getattr(default, option)
    assert set(OFFICIAL) - {"precision"} <= set(FoldsformerConfig.later_options)
    assert paper.frames == 6  # the official train.yaml's num_frames
    assert offline_paper() == paper


def test_the_official_frames_index_is_a_stretch_of_the_episode():
    # the official eval.py's frames_idx: 4, 3 and 2 steps
    assert stretched(5, 5) == [0, 1, 2, 3, 4]
    assert stretched(4, 5) == [0, 1, 2, 3, 3]
    assert stretched(3, 5) == [0, 1, 1, 2, 2]
    assert stretched(2, 5) == [0, 1, 1, 1, 1]


def test_masked_depth_is_the_depth_on_the_cloth_and_zero_on_the_table():
    depth = np.array([[1.0, 0.99, np.inf, 0.99995]], np.float32)  # table, cloth, miss, noise
    plain = masked_depth(depth, 1.0, 0.0, 0.0)
    assert plain[0, 0] == 0 and plain[0, 2] == 0 and plain[0, 3] == 0
    assert plain[0, 1] == pytest.approx(0.99)
    moved = masked_depth(depth, 1.0, 0.65, 0.0)  # as the official camera, 0.65 m up
    assert moved[0, 1] == pytest.approx(0.64)
    quantised = masked_depth(depth, 1.0, 0.65, 1 / 255)
    assert quantised[0, 1] == pytest.approx(np.floor(0.64 * 255) / 255)
    assert quantised[0, 0] == 0


def _frames(config, steps: int, size: int = 32):
    start = np.full((size, size), 1.0, np.float32)
    start[8:24, 8:24] = 0.99
    goals = [np.where(start < 1, 0.99 - 0.004 * (k + 1), 1.0).astype(np.float32)
             for k in range(steps)]
    return start, goals, config_frames(config, start, goals, start, 1.0)


def test_the_official_layout_puts_the_first_frame_first_and_ends_on_the_goal():
    config = PRESETS["paper"]
    start, goals, (frames, valid) = _frames(config, 2)
    assert frames.shape == (6, 32, 32) and valid.all() and valid.shape == (5,)
    value = lambda d: masked_depth(d, 1.0, config.depth_camera_m,  # noqa: E731
                                   config.depth_quantum_m)
    for slot, index in enumerate(stretched(3, 5), start=1):
        assert np.array_equal(frames[slot], value([start, *goals][index]))
    assert np.array_equal(frames[-1], value(goals[-1]))
    # acting: the current frame unquantised (the official eval.py renders it)
    acting, _ = config_frames(config, start, goals, start, 1.0, acting=True)
    assert not np.array_equal(acting[0], frames[0])
    assert np.array_equal(acting[1:], frames[1:])


def test_the_first_frame_comes_from_the_context_or_a_one_line_error():
    depth = np.ones((8, 8), np.float32)
    first = Keyframe(np.zeros((8, 8, 3), np.uint8), depth * 0.5, depth > 0, "")
    obs = Observation(rgb=np.zeros((8, 8, 3), np.uint8), depth=depth, mask=depth > 0,
                      camera=Camera(), instruction="", task="corner", step_index=2,
                      context=(first, first))
    assert np.array_equal(start_frame(obs), first.depth)
    assert start_frame(replace(obs, step_index=0, context=())) is depth
    with pytest.raises(ValueError, match="step 2 carries 1 context") as error:
        start_frame(replace(obs, context=(first,)))
    assert "\n" not in str(error.value)


def _model(config, seed: int = 0):
    return FoldsformerMethod().new_model(config, 0, seed).eval()


def test_the_official_token_layout_is_a_reindexing_of_the_tokens():
    # one patch per frame: "the first N tokens" are the current frame's, so the official
    # slicing adds every residual to its own token and both layouts agree
    x = torch.rand(2, 6, 16, 16)
    valid = torch.ones(2, 5, dtype=torch.bool)
    one = replace(SMALL_PAPER, image_size=16)
    with torch.no_grad():
        assert torch.allclose(_model(one)(x, valid),
                              _model(replace(one, token_layout="frames"))(x, valid),
                              atol=1e-6)
        x = torch.rand(2, 6, 64, 64)
        official = _model(SMALL_PAPER)
        frames = _model(replace(SMALL_PAPER, token_layout="frames"))
        frames.load_state_dict(official.state_dict())
        assert (official(x, valid) - frames(x, valid)).abs().max() > 1e-4


def test_the_official_initialisation_and_decoders():
    model = _model(SMALL_PAPER)
    assert isinstance(model.blocks[0], OfficialBlock)
    assert model.pick.activation == model.place.activation == "none"  # no ReLU between
    assert not model.time.any()  # the official time embedding starts at zero
    for block in model.blocks:
        assert not block.temporal_fc.weight.any() and not block.temporal_fc.bias.any()
        assert block.spatial.qkv.bias is None and not block.spatial.proj.bias.any()
        assert block.spatial.qkv.weight.abs().max() <= 2.0
        assert float(block.mlp[0].weight.detach().std()) == pytest.approx(0.02, rel=0.2)
    # no activation: the decoder is affine in its input
    tokens = torch.rand(3, 16, 64)
    with torch.no_grad():
        f = lambda t: model.pick(t, (64, 64))  # noqa: E731
        zero = torch.zeros_like(tokens[:1])
        assert torch.allclose(f(tokens[:1] + tokens[1:2]) - f(tokens[1:2]),
                              f(tokens[:1]) - f(zero), atol=1e-5)


def test_the_fusion_scale_is_an_option():
    x, valid = torch.rand(1, 6, 64, 64), torch.ones(1, 5, dtype=torch.bool)
    width = _model(SMALL_PAPER)
    head = _model(replace(SMALL_PAPER, fusion_scale="head"))
    head.load_state_dict(width.state_dict())
    with torch.no_grad():
        for block in width.blocks:  # temporal_fc and fc_o start at zero-ish: wake them
            for p in block.parameters():
                p.add_(0.1)
        head.load_state_dict(width.state_dict())
        assert (width(x, valid) - head(x, valid)).abs().max() > 1e-6


def test_offline_paper_builds_full_size_and_acts_offline():
    config = offline_paper()
    policy = FoldsformerMethod().build(asdict(config), seed=0)
    assert sum(p.numel() for p in policy.model.parameters()) == 11_656_194
    depth = np.full((224, 224), 1.0, np.float32)
    mask = np.zeros((224, 224), bool)
    mask[80:140, 80:140] = True
    depth[mask] = 0.99
    obs = Observation(rgb=np.zeros((224, 224, 3), np.uint8), depth=depth, mask=mask,
                      camera=Camera(), instruction="", task="corner", step_index=0,
                      subgoals=(np.where(mask, 0.985, 1.0).astype(np.float32),))
    u, v = policy.act(obs).right.pick
    assert mask[int(v), int(u)]


def test_every_option_is_a_field_with_a_one_line_error():
    names = {f.name for f in fields(FoldsformerConfig)}
    assert set(OFFICIAL) <= names
    for option in ("frame_value", "subgoal_layout", "block", "token_layout"):
        with pytest.raises(ValueError, match=f"{option} must be one of") as error:
            replace(PRESETS["paper"], **{option: "nope"})
        assert "\n" not in str(error.value)
