"""baselines/common/augment.py: images and pixel labels move together."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")

from baselines.common.augment import (
    augment,
    draw_transform,
    transform_images,
    transform_points,
)

H, W = 40, 60


def test_a_label_after_a_known_rotation():
    # 90 degrees counter-clockwise about the centre (30, 20): 10 px right goes 10 px up
    moved = transform_points(np.array([[40.0, 20.0], [30.0, 25.0]]), 90.0, (0.0, 0.0), H, W)
    np.testing.assert_allclose(moved, [[30.0, 10.0], [35.0, 20.0]], atol=1e-5)
    # then the shift adds on
    moved = transform_points(np.array([40.0, 20.0]), 90.0, (2.0, -3.0), H, W)
    np.testing.assert_allclose(moved, [32.0, 7.0], atol=1e-5)


def _marked(label: tuple[float, float]):
    """An RGB, depth and mask stack with one marked pixel at `label` (a pixel centre)."""
    col, row = int(label[0]), int(label[1])
    rgb = np.full((H, W, 3), 40, np.uint8)
    rgb[row, col] = (255, 0, 0)
    depth = np.full((H, W), 1.0, np.float32)
    depth[row, col] = 0.5
    mask = np.zeros((H, W), bool)
    mask[row, col] = True
    return rgb, depth, mask


def test_a_marked_pixel_moves_where_the_label_moves():
    label = (21.5, 13.5)
    images = _marked(label)
    for seed in range(5):
        out = augment(images, np.array([label]), seed)
        rgb, depth, mask = out.images
        assert (rgb.dtype, depth.dtype, mask.dtype) == (np.uint8, np.float32, np.bool_)
        assert abs(out.angle_deg) <= 5 and max(map(abs, out.shift_uv)) <= 5
        u, v = out.points_uv[0]
        # nearest-sampled mask and depth: the mark lands in the label's pixel (or, when
        # the label falls near a pixel border, a neighbour)
        for marked in (mask, depth < 0.75):
            rows, cols = np.nonzero(marked)
            assert len(rows) >= 1
            assert np.all(np.abs(cols + 0.5 - u) <= 1.0)
            assert np.all(np.abs(rows + 0.5 - v) <= 1.0)
        # bilinear RGB: the reddest pixel is the one containing the label
        red = rgb[..., 0].astype(int) - rgb[..., 1]
        row, col = np.unravel_index(np.argmax(red), red.shape)
        assert abs(col + 0.5 - u) <= 1.0 and abs(row + 0.5 - v) <= 1.0
        # the corners, uncovered by the rotation: the edge (table) repeated, no cloth
        for r, c in ((0, 0), (0, -1), (-1, 0), (-1, -1)):
            assert tuple(rgb[r, c]) == (40, 40, 40) and depth[r, c] == 1.0 and not mask[r, c]


def test_seeded_pure_and_zero_transform_is_identity():
    images = _marked((10.5, 10.5))
    before = [im.copy() for im in images]
    a = augment(images, np.array([[10.5, 10.5]]), 7)
    b = augment(images, np.array([[10.5, 10.5]]), np.random.default_rng(7))
    for x, y in zip(a.images, b.images, strict=True):
        np.testing.assert_array_equal(x, y)
    for x, z in zip(images, before, strict=True):
        np.testing.assert_array_equal(x, z)  # inputs untouched
    assert draw_transform(7) == (a.angle_deg, a.shift_uv)
    for x, y in zip(transform_images(images, 0.0, (0.0, 0.0)), images, strict=True):
        np.testing.assert_array_equal(x, y)
    # a whole-pixel shift moves images exactly
    rgb = transform_images(images[:1], 0.0, (3.0, -2.0))[0]
    np.testing.assert_array_equal(rgb[8, 13], (255, 0, 0))
