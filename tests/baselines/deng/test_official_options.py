"""The options with which `paper` computes what the official code computes (DengConfig;
docs/deng.md, "Against the official code"): each against the official function it
follows, written out here from Model/model.py, utils/graph.py and utils/dataset.py."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from baselines.deng.config import PRESETS, TINY_TEXT, DengConfig
from baselines.deng.data import graph_inputs
from baselines.deng.fusion import ViTFusion
from baselines.deng.loss import duplicates, pick_loss
from baselines.deng.points import farthest_points, voxel_downsample
from harness.camera import Camera

TINY = PRESETS["tiny"]


def test_paper_sets_every_official_value():
    paper = PRESETS["paper"]
    official = {"depth_input": "masked_depth", "fps_start": "random", "fewer_points": "repeat",
                "voxel_origin": "min_bound", "graph_augment": "unaugmented",
                "pick_label_depth": "transposed", "text_padding": "clip_zeros",
                "text_dtype": "float16", "text_projection": False, "fusion_block": "vit",
                "final_norm": False, "place_relu": False, "token_init": "randn",
                "pick_snap": "none", "graph_encoder": "pretrained", "batch_size": 15,
                "lr": 1e-4, "epochs": 100, "lr_schedule": "constant", "precision": "fp32",
                "val_fraction": 0.0, "grad_clip": None, "weight_decay": 0.0,
                "text_max_length": 77, "fusion_dim": 512, "fusion_layers": 8,
                "fusion_heads": 16, "mlp_ratio": 4.0, "pick_loss": "bce", "place_loss": "bce"}
    assert {k: getattr(paper, k) for k in official} == official
    # the defaults are the behaviour before the options: small and tiny keep it
    default = DengConfig()
    for name in ("small", "tiny"):
        for option in DengConfig.later_options[-16:]:  # the two-arm options too
            assert getattr(PRESETS[name], option) == getattr(default, option), (name, option)


def test_farthest_points_repeat_the_first_voxel_when_too_few():
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0]], float)
    sampled = farthest_points(points, 5, start=1, repeat=True)
    assert sampled.tolist() == [[1, 0, 0], [0, 2, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]
    assert len(farthest_points(points, 5)) == 3  # ours: pad instead


def test_the_min_bound_grid_starts_half_a_voxel_below_the_cloud():
    points = np.array([[0.26, 0, 0], [0.74, 0, 0], [0.76, 0, 0]])
    assert len(voxel_downsample(points, 1.0)) == 1  # all in the world's cell [0, 1)
    # open3d's cells: [0.26 - 0.5, 0.76), [0.76, 1.76): the last point apart
    assert len(voxel_downsample(points, 1.0, "min_bound")) == 2


def test_masked_depth_is_one_channel_of_metric_depth(dg):
    depth, mask = dg.square_cloth(40)
    config = replace(TINY, depth_input="masked_depth", fewer_points="repeat")
    image, points, valid = graph_inputs(depth, mask, Camera(), config)
    assert image.shape == (1, *depth.shape)
    assert np.array_equal(image[0], np.where(mask, depth, 0))
    assert valid.all() and len(points) == TINY.num_points


def test_duplicates_are_the_official_multi_hot_label():
    points = torch.tensor([[[0.0, 0, 0], [1, 1, 1], [0, 0, 0]]])
    target = duplicates(points, torch.tensor([2]), torch.ones(1, 3, dtype=torch.bool))
    assert target.tolist() == [[1.0, 0.0, 1.0]]
    logits = torch.randn(1, 3)
    official = torch.nn.BCEWithLogitsLoss()(logits, target)
    assert torch.allclose(pick_loss(logits, torch.tensor([2]), torch.ones(1, 3, dtype=torch.bool),
                                    "bce", target), official)


def test_vit_fusion_is_the_official_transformer():
    """x + to_out(softmax(q k^T / sqrt(d)) v) of LayerNorm(x), then x + FF(LayerNorm(x))."""
    torch.manual_seed(0)
    config = replace(TINY, fusion_layers=1, fusion_heads=2)
    fusion = ViTFusion(config, 8).eval()
    layer = fusion.layers[0]
    x = torch.randn(2, 5, 8)
    q, k, v = layer.to_qkv(layer.attn_norm(x)).chunk(3, -1)
    heads = [t.reshape(2, 5, 2, 4).permute(0, 2, 1, 3) for t in (q, k, v)]
    attention = torch.softmax(heads[0] @ heads[1].transpose(-1, -2) * 4 ** -0.5, -1)
    out = (attention @ heads[2]).permute(0, 2, 1, 3).reshape(2, 5, 8)
    y = x + layer.to_out(out)
    y = y + layer.ff(layer.ff_norm(y))
    assert torch.allclose(fusion(x), y, atol=1e-6)
    assert layer.to_qkv.bias is None


def test_clip_zeros_pads_with_zero_ids_and_masks_nothing():
    from baselines.deng.text import ClipZerosText, load_text_encoder

    config = replace(TINY, text_padding="clip_zeros")
    text = load_text_encoder(config)
    assert isinstance(text, ClipZerosText)
    seen = {}
    forward = text.tower.forward

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return forward(*args, **kwargs)

    text.tower.forward = spy
    tokens, pads = text(["Fold it."])
    assert not pads.any() and "attention_mask" not in seen
    ids = seen["input_ids"][0]
    assert ids[-1] == 0 and (ids != 0).sum() < len(ids)
    assert tokens.shape[:2] == (1, config.text_max_length)


def test_the_paper_layout_runs_end_to_end(dg):
    """A tiny model with every official option: a loss and an action, nothing masked."""
    from baselines.deng.loss import loss_function

    config = replace(TINY, **{k: getattr(PRESETS["paper"], k) for k in (
        "depth_input", "fps_start", "fewer_points", "voxel_origin", "pick_label_depth",
        "text_padding", "fusion_block", "final_norm", "place_relu", "token_init",
        "pick_snap")}, text_projection=False, text_config={**TINY_TEXT, "hidden_size": 32})
    policy = dg.build_policy(config)
    batch = dg.training_batch(config, size=2)
    loss = loss_function(config)(policy.model, batch)
    assert torch.isfinite(loss)
    depth, mask = dg.square_cloth(60)
    assert policy.act(dg.observation(depth, mask)).right is not None


def test_offline_paper_is_paper_without_downloads():
    from dataclasses import asdict

    from baselines.deng.config import CLIP_TEXT_CONFIG, offline_paper

    offline, paper = asdict(offline_paper()), asdict(PRESETS["paper"])
    changed = {k for k in paper if offline[k] != paper[k]}
    assert changed == {"text_model", "text_config", "text_tokenizer", "graph_encoder"}
    assert offline["text_config"] == CLIP_TEXT_CONFIG and offline["graph_encoder"] == "frozen"


class _Base:
    """A DemoTorchDataset stand-in with one sample: `arrays_at` gives it shifted (the
    epoch's augmentation), `arrays` as recorded."""

    samples = ((0, 0, 0),)
    seed, epoch = 0, 0

    def __init__(self, depth, mask, pick_px):
        self.recorded = {"depth": depth, "mask": mask, "pick_px": pick_px,
                         "arm_active": np.array([False, True])}

    def __len__(self):
        return 1

    def camera(self, d, e):
        return Camera()

    def arrays(self, index, transform=None):
        return dict(self.recorded)

    def arrays_at(self, index):
        moved = dict(self.recorded)
        moved["depth"] = np.roll(self.recorded["depth"], 30, axis=1)
        moved["mask"] = np.roll(self.recorded["mask"], 30, axis=1)
        moved["pick_px"] = self.recorded["pick_px"] + [30, 0]
        return moved

    def tensors(self, arrays):
        return {}


def test_unaugmented_graph_comes_from_the_recorded_frame(dg):
    from baselines.deng.data import DengSamples, frame_points

    depth, mask = dg.square_cloth(40)
    base = _Base(depth, mask, np.array([[0, 0], [100.5, 100.5]], np.float32))
    ours = DengSamples(base, TINY)[0]
    official = DengSamples(base, replace(TINY, graph_augment="unaugmented"))[0]
    recorded, _ = frame_points(depth, mask, Camera(), TINY)
    moved, _ = frame_points(*(base.arrays_at(0)[k] for k in ("depth", "mask")), Camera(), TINY)
    assert np.array_equal(official["points"].numpy(), recorded)
    assert np.array_equal(ours["points"].numpy(), moved)
    # the image moves either way
    assert torch.equal(official["depth_input"], ours["depth_input"])
    # the pick label: the recorded frame's point nearest the recorded pick
    from baselines.deng.data import pick_target
    from baselines.deng.points import nearest_point

    target = pick_target(base.recorded["pick_px"][1], depth, Camera(), TINY)
    valid = official["points_valid"].numpy()
    assert int(official["pick_node"][1]) == nearest_point(recorded[valid], target)
