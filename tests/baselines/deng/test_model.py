"""The network: forward shapes with fewer than 200 points, one training step lowers the
loss, a save/load round trip gives identical outputs, the pretrained-encoder option, and
one-line errors for bad options."""

from __future__ import annotations

from dataclasses import asdict, replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.deng.config import PRESETS, DengConfig  # noqa: E402
from baselines.deng.gnn import save_encoder  # noqa: E402
from baselines.deng.loss import loss_function, pick_loss, place_loss  # noqa: E402
from baselines.deng.model import PADDED_LOGIT  # noqa: E402
from harness.methods.registry import get_method  # noqa: E402

TINY = PRESETS["tiny"]


def test_a_small_cloth_gives_fewer_nodes_and_masked_pick_logits(dg):
    batch = dg.training_batch(TINY, size=2)
    batch["points_valid"][0, 50:] = False  # the first sample: 50 points only
    model = dg.build_model(TINY, 0).eval()
    with torch.no_grad():
        pick, place = model(batch["depth_input"], batch["points"], batch["points_valid"],
                            batch["instruction"])
    assert pick.shape == (2, 1, 200) and place.shape == (2, 1, dg.IMAGE, dg.IMAGE)
    assert torch.all(pick[0, 0, 50:] == PADDED_LOGIT)
    assert torch.all(pick[0, 0, :50] > PADDED_LOGIT / 2)
    assert torch.isfinite(place).all()


def test_one_training_step_lowers_the_loss_on_a_fixed_batch(dg, one_step):
    model = dg.build_model(TINY, 0).train()
    before, after = one_step(model, loss_function(TINY), dg.training_batch(TINY, size=4, seed=1),
                             TINY.lr)
    assert model.gnn.edge_encoder[0].weight.grad.abs().sum() > 0  # trained end to end
    assert model.patch_embed.weight.grad.abs().sum() > 0
    assert all(p.grad is None for p in model.text.parameters())  # the frozen text tower
    assert after < before


def test_a_pick_conditioned_place_follows_the_picked_point_and_trains(dg, one_step):
    """place_conditioning "pick": the place map changes with the node it is told was
    picked; without one it uses the most likely node, which is what acting does; training
    passes the labelled node (teacher forcing) and reaches the conditioning layer."""
    config = replace(TINY, place_conditioning="pick")
    batch = dg.training_batch(config, size=2, seed=2)
    model = dg.build_model(config, 0).eval()
    inputs = (batch["depth_input"], batch["points"], batch["points_valid"],
              batch["instruction"])
    with torch.no_grad():
        pick, free = model(*inputs)
        chosen = pick.argmax(-1)
        _, told = model(*inputs, pick_nodes=chosen)
        _, other = model(*inputs, pick_nodes=(chosen + 1) % 10)
    assert torch.equal(free, told)
    assert not torch.allclose(told, other, atol=1e-4)
    plain = dg.build_model(TINY, 0).eval()
    assert plain.pick_to_place is None
    with torch.no_grad():  # Deng's place ignores the pick it is told
        assert torch.equal(plain(*inputs)[1], plain(*inputs, pick_nodes=chosen + 1)[1])
    model.train()
    before, after = one_step(model, loss_function(config), batch, config.lr)
    assert model.pick_to_place[0].weight.grad.abs().sum() > 0
    assert after < before


def test_the_pick_loss_is_dengs_bce_over_the_valid_points_only():
    """Deng et al.'s train.py: BCEWithLogits against a one-hot over the sampled points. The
    mean runs over a sample's valid points, so padding neither adds to it nor dilutes it."""
    torch.manual_seed(0)
    logits = torch.randn(2, 6)
    labels = torch.tensor([1, 3])
    valid = torch.tensor([[True] * 6, [True] * 4 + [False] * 2])
    got = pick_loss(logits, labels, valid, "bce")
    for b, n in enumerate((6, 4)):
        target = torch.zeros(n)
        target[labels[b]] = 1.0
        want = torch.nn.functional.binary_cross_entropy_with_logits(logits[b, :n], target)
        assert torch.isclose(got[b], want)
    moved = logits.clone()
    moved[1, 4:] = 50.0  # the padded points' logits do not matter
    assert torch.equal(pick_loss(moved, labels, valid, "bce"), got)
    # Deng's loss in the paper preset; small keeps the cross-entropy that scored best on CPU
    # (baselines/deng/config.py, README.md "Deng et al.")
    assert TINY.pick_loss == PRESETS["paper"].pick_loss == "bce"
    assert PRESETS["small"].pick_loss == "cross_entropy"
    ce = pick_loss(logits, labels, valid, "cross_entropy")
    assert torch.allclose(ce, torch.nn.functional.cross_entropy(logits, labels, reduction="none"))


def test_the_place_cross_entropy_is_a_softmax_over_pixels_and_trains(dg, one_step):
    """place_loss "cross_entropy": a softmax over the map's pixels against the normalised
    Gaussian target, on the pick cross-entropy's scale where Deng's mean BCE is ~0.01;
    Deng's BCE stays the default, and one step on it lowers the loss."""
    torch.manual_seed(0)
    logits = torch.randn(2, 8, 8)
    target = torch.zeros(2, 8, 8)
    target[0, 2, 3] = 1.0
    target[1, 5, 1] = 1.0
    ce = place_loss(logits, target, "cross_entropy")
    want = torch.nn.functional.cross_entropy(logits.flatten(1), torch.tensor([19, 41]),
                                             reduction="none")
    assert torch.allclose(ce, want)  # a one-pixel target: CLIPort's one-hot loss
    bce = place_loss(logits, target, "bce")
    assert torch.allclose(bce, torch.nn.functional.binary_cross_entropy_with_logits(
        logits, target, reduction="none").mean((-2, -1)))
    assert TINY.place_loss == PRESETS["paper"].place_loss == "bce"
    assert PRESETS["small"].place_loss == "cross_entropy"  # the CPU runs' best
    config = replace(TINY, place_loss="cross_entropy", pick_loss="cross_entropy")
    model = dg.build_model(config, 0).train()
    before, after = one_step(model, loss_function(config), dg.training_batch(config, size=4,
                                                                             seed=1), config.lr)
    assert before > 1.0  # log(64 x 64) = 8.3 for the place at the start, not ~0.7
    assert after < before
    policy = dg.build_policy(config, 0)
    policy.act(dg.observation(*dg.square_cloth(100)))
    place_map = policy.last_heatmaps()["place"]
    assert np.isclose(place_map.sum(), 1.0, atol=1e-4)  # the picture shows the softmax


def test_save_and_load_give_identical_outputs(dg, tmp_path):
    policy = dg.build_policy(TINY, 3)
    obs = dg.observation(*dg.square_cloth(100))
    before = dg.outputs(policy, obs)
    action = policy.act(obs)
    policy.save(tmp_path)
    loaded = get_method("deng").load(tmp_path)
    after = dg.outputs(loaded, obs)
    assert torch.equal(before[2], after[2]) and torch.equal(before[3], after[3])
    assert loaded.act(obs) == action
    assert loaded.config == asdict(TINY)


def test_a_pretrained_graph_encoder_is_loaded_and_frozen(dg, tmp_path):
    source = dg.build_model(TINY, 5)
    path = tmp_path / "encoder.safetensors"
    save_encoder(source.gnn, path)
    config = replace(TINY, graph_encoder="pretrained", graph_encoder_path=str(path))
    model = dg.build_model(config, 0)
    for (name, a), b in zip(source.gnn.state_dict().items(),
                            model.gnn.state_dict().values(), strict=True):
        assert torch.equal(a, b), name
    assert not any(p.requires_grad for p in model.gnn.parameters())
    with pytest.raises(FileNotFoundError, match="graph_encoder_path"):
        dg.build_model(replace(config, graph_encoder_path=str(tmp_path / "none")), 0)


@pytest.mark.parametrize("changes, message", [
    ({"graph_encoder": "vcd"}, "graph_encoder must be one of end_to_end, pretrained, frozen"),
    ({"fusion_block": "perceiver"}, "fusion_block must be one of torch, vit"),
    ({"depth_input": "rgb"}, "depth_input must be one of mask_height, masked_depth"),
    ({"text_train": "lora"}, "text_train must be one of frozen, full"),
    ({"arms": 3}, "arms must be one of 1, 2"),
    ({"arms": 2, "pick_loss": "cross_entropy"}, "idle_maps 'zeros' .* needs pick_loss"),
    ({"pick_loss": "focal"}, "pick_loss must be one of bce, cross_entropy"),
    ({"place_loss": "focal"}, "place_loss must be one of bce, cross_entropy"),
    ({"place_conditioning": "text"}, "place_conditioning must be one of none, pick"),
    ({"image_size": 100}, "not a multiple of patch_size"),
])
def test_bad_options_are_one_line_errors(changes, message):
    with pytest.raises(ValueError, match=message) as error:
        DengConfig(**changes)
    assert "\n" not in str(error.value)


def test_presets_keep_the_papers_graph_input():
    for name in ("small", "paper"):
        config = PRESETS[name]
        assert (config.num_points, config.voxel_size, config.radius, config.gnn_dim) == \
            (200, 0.0125, 0.045, 128)
    paper = PRESETS["paper"]
    assert (paper.fusion_dim, paper.fusion_layers, paper.fusion_heads) == (512, 8, 16)
    assert np.isclose(paper.lr, 1e-4) and paper.epochs == 100
