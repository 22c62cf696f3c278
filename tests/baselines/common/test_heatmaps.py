"""baselines/common/heatmaps.py: targets peak at their points, read-outs recover them."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from baselines.common.heatmaps import (  # noqa: E402
    argmax_pixel,
    argmax_pixels,
    gaussian_target,
    gaussian_targets,
    heatmap_cross_entropy,
    rotated_crops,
)

H, W = 48, 64


def test_target_peaks_at_the_point_with_value_one():
    t = gaussian_target((20.5, 10.5), H, W, sigma_px=3.0)
    assert t.shape == (H, W) and t.dtype == torch.float32
    assert t[10, 20] == 1.0 and t.max() == 1.0
    assert int(t.argmax()) == 10 * W + 20
    # a sub-pixel point peaks at exactly 1 in the pixel containing it
    t = gaussian_target((7.9, 30.2), H, W, sigma_px=2.0)
    assert t[30, 7] == 1.0 and (t < 1.0).sum() == H * W - 1


def test_two_points_give_two_peaks_of_one():
    for sigma in (2.0, 8.0):  # separated and heavily overlapping
        t = gaussian_target([(10.5, 10.5), (16.5, 12.5)], H, W, sigma_px=sigma)
        assert t[10, 10] == 1.0 and t[12, 16] == 1.0
        assert t.max() == 1.0 and int((t == 1.0).sum()) == 2


def test_target_refuses_points_outside_the_image():
    with pytest.raises(ValueError, match="outside"):
        gaussian_target((W + 0.5, 3.0), H, W)


def test_argmax_recovers_the_point_exactly():
    for point in [(0.5, 0.5), (33.5, 17.5), (W - 0.5, H - 0.5)]:
        assert argmax_pixel(gaussian_target(point, H, W)) == point
    batch = gaussian_targets(torch.tensor([[5.5, 6.5], [40.5, 30.5]]), H, W)
    assert argmax_pixels(batch).tolist() == [[5.5, 6.5], [40.5, 30.5]]


def test_mask_snaps_an_off_mask_argmax_to_the_nearest_mask_pixel():
    heat = gaussian_target((10.5, 10.5), H, W)
    mask = torch.zeros(H, W, dtype=torch.bool)
    mask[10, 14] = True  # 4 px right of the argmax
    mask[30:40, 40:60] = True  # a larger, farther region of higher-ranked pixels
    assert argmax_pixel(heat, mask) == (14.5, 10.5)
    # on the mask already: unchanged; an empty mask: not snapped
    mask[10, 10] = True
    assert argmax_pixel(heat, mask) == (10.5, 10.5)
    assert argmax_pixel(heat, torch.zeros(H, W, dtype=torch.bool)) == (10.5, 10.5)


def test_rotated_crop_of_a_pattern_is_the_pattern_rotated():
    g = torch.Generator().manual_seed(0)
    feats = torch.rand(1, 2, H, W, generator=g)
    centre = torch.tensor([[30.5, 20.5]])  # a pixel centre, odd size: samples on centres
    crops = rotated_crops(feats, centre, 9, [0.0, 90.0, 180.0, -90.0])
    assert crops.shape == (1, 4, 2, 9, 9)
    assert torch.allclose(crops[0, 0], feats[0, :, 16:25, 26:35], atol=1e-6)
    for k, i in ((1, 1), (2, 2), (-1, 3)):
        assert torch.allclose(crops[0, i], torch.rot90(crops[0, 0], k, dims=(-2, -1)),
                              atol=1e-5)
    # any angle: bilinear sampling is exact on a linear ramp f = u + 2 v, so the crop at
    # +30 degrees holds the ramp read at the offsets turned back by 30 degrees
    u = torch.arange(W, dtype=torch.float64) + 0.5
    v = torch.arange(H, dtype=torch.float64) + 0.5
    ramp = (u[None] + 2 * v[:, None])[None, None]
    crop = rotated_crops(ramp, torch.tensor([[31.0, 22.0]]), 8, [30.0])[0, 0, 0]
    d = torch.arange(8, dtype=torch.float64) + 0.5 - 4.0
    dv, du = torch.meshgrid(d, d, indexing="ij")
    a = torch.deg2rad(torch.tensor(30.0, dtype=torch.float64))
    su = torch.cos(a) * du - torch.sin(a) * dv  # R^-1 d, R turning counter-clockwise
    sv = torch.sin(a) * du + torch.cos(a) * dv
    assert torch.allclose(crop, (31.0 + su) + 2 * (22.0 + sv), atol=1e-9)


def test_heatmap_cross_entropy_is_least_for_the_target_itself():
    """The cross-entropy against a normalised Gaussian target: at its minimum (the target's
    entropy) when the softmax is the target, larger for a map peaked elsewhere or flat."""
    targets = gaussian_targets(torch.tensor([[20.5, 10.5], [40.5, 30.5]]), H, W, 3.0)
    probs = targets.flatten(1) / targets.flatten(1).sum(1, keepdim=True)
    entropy = -(probs * probs.clamp(min=1e-30).log()).sum(1)
    exact = heatmap_cross_entropy(probs.clamp(min=1e-30).log().reshape(2, H, W), targets)
    assert torch.allclose(exact, entropy, atol=1e-4)
    shifted = heatmap_cross_entropy(targets.flip(0) * 10.0, targets)
    flat = heatmap_cross_entropy(torch.zeros(2, H, W), targets)
    assert torch.all(exact < flat) and torch.all(flat < shifted)
    assert torch.allclose(flat, torch.full((2,), float(torch.log(torch.tensor(H * W * 1.0)))))
    with pytest.raises(ValueError, match="both be"):
        heatmap_cross_entropy(torch.zeros(H, W), torch.zeros(H, W))


def test_pixel_softmax_is_one_distribution_over_the_trailing_dims():
    from baselines.common.heatmaps import pixel_softmax

    logits = torch.randn(3, 4, 5, generator=torch.Generator().manual_seed(0))
    joint = pixel_softmax(logits)  # over rotations and pixels, as CLIPort's place
    assert joint.shape == logits.shape and torch.isclose(joint.sum(), torch.tensor(1.0))
    per_map = pixel_softmax(logits, -2)  # one per map
    assert torch.allclose(per_map.sum((-2, -1)), torch.ones(3))
    assert torch.equal(per_map[1], pixel_softmax(logits[1]))
    assert torch.equal(joint.argmax(), logits.argmax())
