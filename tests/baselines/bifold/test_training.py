"""BiFold's loss and one optimiser step: the loss goes down on a fixed batch, gradients go
where the train modes say."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.bifold.loss import loss_function  # noqa: E402
from baselines.bifold.method import BiFoldMethod  # noqa: E402
from baselines.common.heatmaps import gaussian_targets  # noqa: E402
from baselines.common.readout import RIGHT  # noqa: E402


@pytest.mark.parametrize("frames", [3, 0], ids=["bifold", "bifold_no_context"])
def test_one_training_step_lowers_the_loss_on_a_fixed_batch(bf, one_step, frames):
    config = bf.tiny(text_train="frozen", lr=1e-3)
    model = build_model(config, frames, 0).train()
    before, after = one_step(model, loss_function(config), bf.training_batch(4, frames, seed=1),
                             config.lr)
    # the image tower trains ("full"), the frozen text tower does not
    assert model.vision.embeddings.patch_embedding.weight.grad.abs().sum() > 0
    assert model.pick.convs[0].weight.grad.abs().sum() > 0
    assert model.place.convs[-1].weight.grad.abs().sum() > 0
    assert all(p.grad is None for p in model.text.parameters())
    assert after < before


def build_model(config, context_frames, seed):
    return BiFoldMethod().new_model(config, context_frames, seed)


def test_the_loss_is_bce_against_the_right_arms_gaussians(bf):
    """Logits that are the targets' logit score less than their opposite; the left arm's
    row of the labels plays no part."""
    config = bf.tiny()
    batch = bf.training_batch(2, 0, seed=2)
    h = w = bf.IMAGE
    pick = gaussian_targets(batch["pick_px"][:, RIGHT], h, w, config.sigma_px)
    place = gaussian_targets(batch["place_px"][:, RIGHT], h, w, config.sigma_px)
    target = torch.stack([pick, place], 1).clamp(1e-4, 1 - 1e-4)

    loss_fn = loss_function(config)
    good = loss_fn(bf.FixedLogits(torch.logit(target)), batch)
    bad = loss_fn(bf.FixedLogits(torch.logit(1 - target)), batch)
    assert good < bad
    moved = dict(batch, pick_px=batch["pick_px"].clone())
    moved["pick_px"][:, 0] = 100.0  # the idle left arm's row
    assert torch.equal(loss_fn(bf.FixedLogits(torch.logit(target)), moved), good)
    expected = torch.nn.functional.binary_cross_entropy(target, torch.stack([pick, place],
                                                                             1))
    assert torch.allclose(good, expected, atol=1e-5)
