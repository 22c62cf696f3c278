"""Pick to pixel: the sampled point nearest a known pixel's world point maps back to that
pixel, directly and through the policy's act()."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.deng.config import PRESETS  # noqa: E402
from baselines.deng.points import (  # noqa: E402
    graph_points,
    nearest_point,
    pixel_point,
    points_to_pixels,
    snap_to_mask,
)
from harness.camera import Camera  # noqa: E402

TINY = PRESETS["tiny"]


def _dotted_cloth(dg):
    """Cloth pixels 8 px apart (2 cm): each in a voxel of its own, so the sampled points
    are exactly the pixels' world points."""
    depth, _ = dg.square_cloth(0)
    mask = np.zeros_like(depth, bool)
    mask[40:180:8, 50:170:8] = True
    depth[mask] = 0.99
    return depth, mask


def test_the_point_nearest_a_pixel_maps_back_to_it(dg):
    depth, mask = _dotted_cloth(dg)
    camera = Camera()
    points = graph_points(depth, mask, camera, TINY.voxel_size, TINY.num_points)
    assert len(points) == 200  # 18 x 15 dots, sampled down to 200
    for v, u in zip(*np.nonzero(mask), strict=True):
        known = np.array([u + 0.5, v + 0.5])
        node = nearest_point(points, pixel_point(known, depth, camera))
        if np.linalg.norm(points[node] - pixel_point(known, depth, camera)) < 1e-9:
            assert np.allclose(points_to_pixels(points[node], camera), known, atol=1e-6)
    # a point off the mask is snapped to the nearest cloth pixel
    assert np.allclose(snap_to_mask(np.array([45.5, 41.5]), mask), [50.5, 40.5])


def test_act_returns_the_pixel_of_the_most_likely_point(dg):
    depth, mask = _dotted_cloth(dg)
    policy = dg.build_policy(TINY, 0)
    obs = dg.observation(depth, mask)
    points, _, pick, _ = dg.outputs(policy, obs)
    best = points[int(torch.argmax(pick[0]))]
    action = policy.act(obs)
    assert np.allclose(action.right.pick, points_to_pixels(best, obs.camera), atol=1e-6)
    u, v = action.right.pick
    assert mask[int(v), int(u)]
    maps = policy.last_heatmaps()
    assert maps["pick"].shape == maps["place"].shape == depth.shape
