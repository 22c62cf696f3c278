"""Every learned method's `small` preset trains with the one recipe, and the recipe's
losses are what they say (baselines/common/options.py `SMALL_RECIPE`)."""

from __future__ import annotations

from dataclasses import replace

import pytest

torch = pytest.importorskip("torch")

from baselines.bifold.config import PRESETS as BIFOLD  # noqa: E402
from baselines.bifold.loss import map_losses  # noqa: E402
from baselines.cliport.config import PRESETS as CLIPORT  # noqa: E402
from baselines.cliport.loss import _gaussian_loss  # noqa: E402
from baselines.common.heatmaps import gaussian_targets, heatmap_cross_entropy  # noqa: E402
from baselines.common.options import SMALL_RECIPE  # noqa: E402
from baselines.deng.config import PRESETS as DENG  # noqa: E402
from baselines.foldsformer.config import PRESETS as FOLDSFORMER  # noqa: E402
from harness.methods.registry import get_method  # noqa: E402

LEARNED = ("bifold", "bifold_no_context", "deng", "cliport", "foldsformer")
# each method's recipe losses in `small`, and the official ones its `paper` keeps
RECIPE_LOSSES = {"bifold": {"heatmap_loss": "cross_entropy"},
                 "bifold_no_context": {"heatmap_loss": "cross_entropy"},
                 "foldsformer": {"heatmap_loss": "cross_entropy"},
                 "cliport": {"labels": "gaussian"},
                 "deng": {"pick_loss": "cross_entropy", "place_loss": "cross_entropy"}}
OFFICIAL_LOSSES = {"bifold": {"heatmap_loss": "bce"}, "foldsformer": {"heatmap_loss": "bce"},
                   "cliport": {"labels": "one_hot"},
                   "deng": {"pick_loss": "bce", "place_loss": "bce"}}


@pytest.mark.parametrize("name", LEARNED)
def test_every_small_preset_is_the_recipe(name):
    small = get_method(name).presets["small"]
    for option, value in {**SMALL_RECIPE, **RECIPE_LOSSES[name]}.items():
        assert getattr(small, option) == value, (name, option)


@pytest.mark.parametrize("presets,name", [(BIFOLD, "bifold"), (FOLDSFORMER, "foldsformer"),
                                          (CLIPORT, "cliport"), (DENG, "deng")])
def test_paper_presets_keep_the_official_losses(presets, name):
    for option, value in OFFICIAL_LOSSES[name].items():
        assert getattr(presets["paper"], option) == value, (name, option)


def _maps(seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    points = torch.rand(3, 2, 2, generator=g) * 40 + 10
    targets = torch.stack([gaussian_targets(points[:, k], 60, 60, 5.0) for k in (0, 1)], 1)
    return torch.randn(3, 2, 60, 60, generator=g), targets


def test_bifold_cross_entropy_is_each_maps_cross_entropy_over_its_pixels():
    logits, targets = _maps()
    config = replace(BIFOLD["small"])
    expected = sum(heatmap_cross_entropy(logits[:, k], targets[:, k]).mean() for k in (0, 1))
    assert torch.allclose(map_losses(logits, targets, config), expected)
    # the BCE of the same maps is another number, on another scale
    bce = map_losses(logits, targets, replace(config, heatmap_loss="bce"))
    assert not torch.allclose(bce, expected)
    with pytest.raises(ValueError, match="heatmap_loss 'cross_entropy' needs"):
        replace(config, loss_maps="sum")


def test_cliports_gaussian_labels_put_the_place_in_the_unrotated_bin():
    """At its minimum when the pick softmax is the pick's Gaussian and the place softmax
    (over rotations x pixels) is the place's Gaussian in bin 0; the same place map in
    another rotation bin costs more."""
    config = replace(CLIPORT["small"])
    pick_px, place_px = torch.tensor([[[20.5, 30.5]] * 2]), torch.tensor([[[40.5, 12.5]] * 2])
    batch = {"pick_px": pick_px, "place_px": place_px}
    h = w = 60
    pick_t = gaussian_targets(pick_px[:, 0], h, w, config.sigma_px)
    place_t = gaussian_targets(place_px[:, 0], h, w, config.sigma_px)

    def log_probs(t: torch.Tensor) -> torch.Tensor:
        p = t.flatten(1) / t.flatten(1).sum(1, keepdim=True)
        return p.clamp(min=1e-30).log().reshape(t.shape)

    place = torch.full((1, 4, h, w), -1e4)
    place[:, 0] = log_probs(place_t)
    best = _gaussian_loss(log_probs(pick_t), place, batch, config)
    wrong_bin = place.roll(1, dims=1)
    worse = _gaussian_loss(log_probs(pick_t), wrong_bin, batch, config)
    entropy = sum(-(p * p.clamp(min=1e-30).log()).sum()
                  for p in (t.flatten() / t.sum() for t in (pick_t, place_t)))
    assert torch.allclose(best, entropy, atol=1e-3)
    assert worse > best + 100
