"""BiFold with two arms (arms "both", docs/bifold.md "Two arms"): four maps, the loss of a
one-arm step under each treatment of the idle arm, the arms that act, and a one-arm
model left exactly as it was."""

from __future__ import annotations

from dataclasses import replace

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.bifold.config import PRESETS, BiFoldConfig, two_arm_config  # noqa: E402
from baselines.bifold.learner import two_arm_act  # noqa: E402
from baselines.bifold.loss import loss_function, two_arm_targets  # noqa: E402
from baselines.bifold.method import BiFoldMethod  # noqa: E402
from baselines.common.arms import instruction_arms  # noqa: E402


def one_arm_batch(bf, frames: int = 3):
    """Two samples: both arms act in the first, only the right one in the second."""
    batch = bf.training_batch(2, frames, seed=3)
    batch["arm_active"] = torch.tensor([[True, True], [False, True]])
    batch["pick_px"][1, 0] = 0.0  # an idle arm's row is zeros, as the dataset gives it
    batch["place_px"][1, 0] = 0.0
    return batch


@pytest.mark.parametrize("frames", [3, 0], ids=["bifold", "bifold_no_context"])
def test_a_two_arm_model_gives_four_maps_and_trains(bf, one_step, frames):
    config = bf.tiny(arms="both", text_train="frozen", lr=1e-3)
    model = BiFoldMethod().new_model(config, frames, 0).train()
    batch = one_arm_batch(bf, frames)
    with torch.no_grad():
        logits = model(batch["rgb"], batch["instruction"], batch["context_rgb"],
                       batch["context_valid"])
    assert logits.shape == (2, 4, bf.IMAGE, bf.IMAGE)
    before, after = one_step(model, loss_function(config), batch, config.lr)
    assert model.left_pick.convs[0].weight.grad.abs().sum() > 0
    assert after < before


def test_ignored_idle_maps_take_no_loss(bf):
    """Under idle_maps "ignored", changing the idle left arm's two maps (and its labels)
    on the one-arm sample leaves the loss as it is; changing an acting arm's changes it."""
    config = bf.tiny(arms="both", idle_maps="ignored")
    batch = one_arm_batch(bf)
    logits = torch.randn(2, 4, bf.IMAGE, bf.IMAGE, generator=torch.Generator().manual_seed(0))
    loss_fn = loss_function(config)
    base = loss_fn(bf.FixedLogits(logits), batch)
    idle = logits.clone()
    idle[1, 0:2] = torch.randn(2, bf.IMAGE, bf.IMAGE) * 10  # sample 1's left pick, place
    moved = dict(batch, pick_px=batch["pick_px"].clone())
    moved["pick_px"][1, 0] = 100.0
    assert torch.equal(loss_fn(bf.FixedLogits(idle), moved), base)
    for sample, map_index in ((1, 2), (1, 3), (0, 0)):  # acting arms' maps
        acting = logits.clone()
        acting[sample, map_index] += 1.0
        assert not torch.equal(loss_fn(bf.FixedLogits(acting), batch), base)


def test_zero_idle_maps_push_the_idle_arm_towards_zero(bf):
    """The official treatment: the idle arm's targets are zeros (not a Gaussian at its
    zero label), so its labels play no part, but maps that are low everywhere score
    better there than maps that are high."""
    config = bf.tiny(arms="both")
    assert config.idle_maps == "zeros"
    batch = one_arm_batch(bf)
    target = two_arm_targets(batch, bf.IMAGE, bf.IMAGE, config.sigma_px)
    assert target[1, :2].abs().sum() == 0 and target[1, 2:].amax() == 1.0
    assert target[0].flatten(1).amax(1).tolist() == [1.0] * 4
    logits = torch.logit(target.clamp(1e-4, 1 - 1e-4))
    loss_fn = loss_function(config)
    base = loss_fn(bf.FixedLogits(logits), batch)
    moved = dict(batch, pick_px=batch["pick_px"].clone())
    moved["pick_px"][1, 0] = 100.0
    assert torch.equal(loss_fn(bf.FixedLogits(logits), moved), base)
    high = logits.clone()
    high[1, 0:2] = 5.0
    assert loss_fn(bf.FixedLogits(high), batch) > base


def test_the_acting_arms_follow_the_confidence_or_the_instruction(bf):
    config = bf.tiny(arms="both")
    obs = [bf.observation("Fold the tshirt in half, bottom to top.", context=0),
           bf.observation("Fold the left sleeve inward only using the left arm.",
                          context=0)]
    logits = torch.full((2, 4, bf.IMAGE, bf.IMAGE), -10.0)
    logits[0, :, 100, 100] = 3.0  # sample 0: both arms confident
    logits[1, 2, 120, 120] = 0.0  # sample 1: only the right pick is above 0.01
    logits[1, 3, 50, 50] = 2.0
    actions, maps = two_arm_act(logits, logits, config, obs)
    assert set(actions[0].arms()) == {"left", "right"}
    assert actions[0].left.pick == (100.5, 100.5)
    assert set(actions[1].arms()) == {"right"}
    assert actions[1].right.pick == (120.5, 120.5) and actions[1].right.place == (50.5, 50.5)
    assert set(maps()) == {"pick", "place"}
    ignored = replace(config, idle_maps="ignored")
    actions, _ = two_arm_act(logits, logits, ignored, obs)
    assert set(actions[0].arms()) == {"left", "right"}
    assert set(actions[1].arms()) == {"left"}  # the instruction's one-arm suffix
    assert instruction_arms("Fold it only using the right arm.") == (False, True)


def test_the_trainer_switch_and_the_one_arm_default():
    """A one-arm config is today's (two maps, the same weights); the two-arm switch keeps
    the official idle treatment with the BCE, and ignores idle maps with the `small`
    recipe's cross-entropy, which cannot be zero everywhere."""
    assert BiFoldConfig().arms == "right"
    assert {"arms", "idle_maps", "arm_threshold"} <= set(BiFoldConfig.later_options)
    assert two_arm_config(PRESETS["tiny"]).idle_maps == "zeros"
    small = two_arm_config(PRESETS["small"])
    assert (small.arms, small.idle_maps) == ("both", "ignored")
    with pytest.raises(ValueError, match="idle_maps 'zeros'") as error:
        replace(PRESETS["small"], arms="both", idle_maps="zeros")
    assert "\n" not in str(error.value)
    one = BiFoldMethod().new_model(PRESETS["tiny"], 0, 0)
    two = BiFoldMethod().new_model(two_arm_config(PRESETS["tiny"]), 0, 0)
    shared = one.state_dict()
    assert set(two.state_dict()) - set(shared) == {
        k for k in two.state_dict() if k.startswith(("left_pick.", "left_place."))}
    assert all(torch.equal(shared[k], two.state_dict()[k]) for k in shared)


class WithDevice(torch.nn.Module):
    """Given logits, and one parameter to say where the model lives."""

    def __init__(self, logits):
        super().__init__()
        self.logits = logits
        self.context_frames = 0
        self.where = torch.nn.Parameter(torch.zeros(1))

    def forward(self, rgb, instructions, context_rgb=None, context_valid=None):
        return self.logits


@pytest.mark.parametrize("arms", ["both", "right"])
def test_the_image_metrics_read_out_every_arm_as_acting_does(bf, arms):
    """`predict` (baselines/common/image_metrics.py's input) gives each arm the pixels and
    the acting flag `act` gives, and the maps behind them, an idle arm's included."""
    from baselines.bifold.learner import act, predict

    config = bf.tiny(arms=arms)
    obs = [bf.observation("Fold the left sleeve inward only using the left arm.", context=0)]
    logits = torch.full((1, 4 if arms == "both" else 2, bf.IMAGE, bf.IMAGE), -10.0)
    logits[0, -2, 120, 120] = 0.0  # the right pick, the only confident one
    logits[0, -1, 50, 60] = 2.0
    if arms == "both":
        logits[0, 0, 70, 80] = -8.0  # the left arm's pick: below the 0.01 threshold
    model = WithDevice(logits)
    (action,), _ = act(model, config, obs)
    (prediction,) = predict(model, config, obs)
    assert set(prediction) == ({"left", "right"} if arms == "both" else {"right"})
    assert {a for a, p in prediction.items() if p.acting} == set(action.arms())
    right = prediction["right"]
    assert (right.pick.pixel, right.place.pixel) == (action.right.pick, action.right.place)
    assert right.pick.scores.shape == (bf.IMAGE, bf.IMAGE)
    assert right.pick.scores[120, 120] == right.pick.scores.max()
    if arms == "both":
        assert prediction["left"].pick.pixel == (80.5, 70.5)
