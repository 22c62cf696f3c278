"""Deng et al. adapted to two grippers (arms 2, docs/deng.md "Two arms"): a pick head over
the graph points and a place map per arm, the loss of a one-arm step under each treatment
of the idle arm, the arms that act, and the one-arm default unchanged."""

from __future__ import annotations

from dataclasses import replace

import pytest

torch = pytest.importorskip("torch")

from baselines.deng.config import PRESETS, DengConfig, two_arm_config  # noqa: E402
from baselines.deng.learner import two_arm_act  # noqa: E402
from baselines.deng.loss import loss_function  # noqa: E402

TINY = PRESETS["tiny"]


class Fixed(torch.nn.Module):
    """Given outputs, and the config a loss reads from the model."""

    def __init__(self, pick, place, config):
        super().__init__()
        self.pick, self.place, self.config = pick, place, config

    def forward(self, depth_input, points, points_valid, instructions, pick_nodes=None):
        return self.pick, self.place


def two_arm_batch(dg):
    """Both arms act in sample 0, only the right one in sample 1."""
    batch = dg.training_batch(TINY, size=2, seed=4)
    batch["arm_active"] = torch.tensor([[True, True], [False, True]])
    batch["pick_node"][0, 0] = 7
    batch["pick_px"][0, 0] = batch["pick_px"][0, 1]
    batch["place_px"][1, 0] = 0.0
    return batch


def outputs(seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(2, 2, 200, generator=g), torch.randn(2, 2, 224, 224, generator=g)


def test_two_heads_per_output_and_a_training_step(dg, one_step):
    config = replace(two_arm_config(TINY), lr=1e-3)
    model = dg.build_model(config, 0).train()
    batch = two_arm_batch(dg)
    with torch.no_grad():
        pick, place = model(batch["depth_input"], batch["points"], batch["points_valid"],
                            batch["instruction"])
    assert pick.shape == (2, 2, 200) and place.shape == (2, 2, dg.IMAGE, dg.IMAGE)
    before, after = one_step(model, loss_function(config), batch, config.lr)
    assert model.pick[0][1].weight.grad.abs().sum() > 0  # the left arm's pick head
    assert after < before


def test_ignored_idle_heads_take_no_loss(dg):
    config = replace(two_arm_config(TINY), idle_maps="ignored")
    batch = two_arm_batch(dg)
    pick, place = outputs()
    loss_fn = loss_function(config)
    base = loss_fn(Fixed(pick, place, config), batch)
    idle_pick, idle_place = pick.clone(), place.clone()
    idle_pick[1, 0] = torch.randn(200) * 10
    idle_place[1, 0] = torch.randn(224, 224) * 10
    assert torch.equal(loss_fn(Fixed(idle_pick, idle_place, config), batch), base)
    acting = place.clone()
    acting[1, 1] += 1.0
    assert not torch.equal(loss_fn(Fixed(pick, acting, config), batch), base)


def test_zero_idle_heads_are_trained_low(dg):
    config = two_arm_config(TINY)
    assert config.idle_maps == "zeros"
    batch = two_arm_batch(dg)
    pick, place = outputs()
    loss_fn = loss_function(config)
    base = loss_fn(Fixed(pick, place, config), batch)
    low_pick, low_place = pick.clone(), place.clone()
    low_pick[1, 0], low_place[1, 0] = -10.0, -10.0
    assert loss_fn(Fixed(low_pick, low_place, config), batch) < base


def test_the_acting_arms_and_their_pixels(dg):
    from baselines.deng.data import graph_inputs

    config = two_arm_config(TINY)
    depth, mask = dg.square_cloth(100)
    obs = [dg.observation(depth, mask, "Fold the towel in half, bottom to top."),
           dg.observation(depth, mask, "Fold it only using the right arm.")]
    graphs = [graph_inputs(o.depth, o.mask, o.camera, config) for o in obs]
    pick = torch.full((2, 2, 200), -10.0)
    pick[0, :, 3] = 2.0
    pick[1, 1, 5] = 2.0  # sample 1: the left arm's head says nothing above 0.01
    place = torch.zeros(2, 2, 224, 224)
    place[:, :, 30, 40] = 1.0
    actions, maps = two_arm_act(config, obs, graphs, pick, place)
    assert set(actions[0].arms()) == {"left", "right"}
    assert set(actions[1].arms()) == {"right"} and actions[1].right.place == (40.5, 30.5)
    u, v = actions[1].right.pick
    assert mask[int(v), int(u)]
    assert set(maps()) == {"pick", "place"}
    ignored = replace(config, idle_maps="ignored")
    actions, _ = two_arm_act(ignored, obs, graphs, pick, place)
    assert set(actions[1].arms()) == {"right"} and set(actions[0].arms()) == {"left", "right"}


def test_the_one_arm_default_and_the_switch():
    assert DengConfig().arms == 1 and TINY.arms == 1
    assert {"idle_maps", "arm_threshold"} <= set(DengConfig.later_options)
    small = two_arm_config(PRESETS["small"])
    assert (small.arms, small.idle_maps) == (2, "ignored")  # the recipe's cross-entropies


class WithDevice(Fixed):
    """Given outputs, and one parameter to say where the model lives."""

    def __init__(self, pick, place, config):
        super().__init__(pick, place, config)
        self.where = torch.nn.Parameter(torch.zeros(1))


@pytest.mark.parametrize("arms", [2, 1])
def test_the_image_metrics_read_out_every_arm_as_acting_does(dg, arms):
    """`predict` (baselines/common/image_metrics.py's input): each arm's pixels and acting
    flag as `act` gives them, the pick scored over the valid sampled points with their
    pixels as candidates, the place over pixels; a one-arm model has the right arm's."""
    from baselines.deng.data import graph_inputs
    from baselines.deng.learner import act, predict

    config = two_arm_config(TINY) if arms == 2 else TINY
    depth, mask = dg.square_cloth(100)
    obs = [dg.observation(depth, mask, "Fold it only using the right arm.")]
    (_, points, valid) = graph_inputs(obs[0].depth, obs[0].mask, obs[0].camera, config)
    pick = torch.full((1, arms, len(points)), -10.0)
    pick[0, -1, 5] = 2.0
    place = torch.zeros(1, arms, 224, 224)
    place[0, :, 30, 40] = 1.0
    model = WithDevice(pick, place, config)
    (action,), _ = act(model, config, obs)
    (prediction,) = predict(model, config, obs)
    assert set(prediction) == ({"left", "right"} if arms == 2 else {"right"})
    assert {a for a, p in prediction.items() if p.acting} == set(action.arms()) == {"right"}
    right = prediction["right"]
    assert (right.pick.pixel, right.place.pixel) == (action.right.pick, action.right.place)
    assert right.pick.scores.shape == (int(valid.sum()),) == (len(right.pick.candidates_px),)
    assert right.place.scores.shape == (224, 224)
