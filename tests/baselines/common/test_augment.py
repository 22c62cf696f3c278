"""baselines/common/augment.py: images and pixel labels move together."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")

from baselines.common.augment import (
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


def test_seeded_draw_and_zero_transform_is_identity():
    images = _marked((10.5, 10.5))
    assert draw_transform(7) == draw_transform(np.random.default_rng(7))
    angle, shift = draw_transform(7)
    assert abs(angle) <= 5 and max(map(abs, shift)) <= 5
    for x, y in zip(transform_images(images, 0.0, (0.0, 0.0)), images, strict=True):
        np.testing.assert_array_equal(x, y)
    # a whole-pixel shift moves images exactly
    rgb = transform_images(images[:1], 0.0, (3.0, -2.0))[0]
    np.testing.assert_array_equal(rgb[8, 13], (255, 0, 0))
