"""The graph input: 200 points from the masked depth, the 0.045 m radius graph with its
[dx, dy, dz, |d|] edge features and centred xyz nodes, a cloth scaled up, and a cloth
with fewer points than 200."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.deng.config import PRESETS  # noqa: E402
from baselines.deng.graph import radius_graph  # noqa: E402
from baselines.deng.points import (  # noqa: E402
    cloth_points,
    farthest_points,
    graph_points,
    pad_points,
    voxel_downsample,
)
from harness.camera import Camera  # noqa: E402

PAPER = PRESETS["paper"]


def _graph(depth, mask):
    points = graph_points(depth, mask, Camera(), PAPER.voxel_size, PAPER.num_points)
    padded, valid = pad_points(points, PAPER.num_points)
    graph = radius_graph(torch.from_numpy(padded)[None], torch.from_numpy(valid)[None],
                         PAPER.radius)
    return points, graph


def test_a_cloth_gives_200_points_on_its_surface(dg):
    depth, mask = dg.square_cloth(120)
    world = cloth_points(depth, mask, Camera())
    assert len(world) == mask.sum()
    assert np.allclose(world[:, 2], 1.0 - 0.995, atol=1e-6)  # the cloth's height
    voxels = voxel_downsample(world, PAPER.voxel_size)
    assert 200 < len(voxels) < len(world)
    keys = np.floor(voxels / PAPER.voxel_size)
    assert len(np.unique(keys, axis=0)) == len(voxels)  # one point per voxel
    points, graph = _graph(depth, mask)
    assert points.shape == (200, 3) and graph.x.shape == (200, 3)
    # farthest points spread out: no two closer than a voxel
    gaps = np.linalg.norm(points[:, None] - points[None], axis=-1) + np.eye(200)
    assert gaps.min() >= PAPER.voxel_size * 0.99


def test_the_radius_graph_holds_exactly_the_pairs_within_the_radius(dg):
    points, graph = _graph(*dg.square_cloth(120))
    x = points - points.mean(0)
    assert np.allclose(graph.x.numpy(), x, atol=1e-6)  # mean-centred xyz nodes
    dist = np.linalg.norm(x[:, None] - x[None], axis=-1)
    expected = {(i, j) for i, j in zip(*np.nonzero(dist <= PAPER.radius), strict=True)
                if i != j}
    src, dst = graph.edge_index.numpy()
    assert set(zip(src.tolist(), dst.tolist(), strict=True)) == expected
    assert len(src) == len(expected) > 0
    assert set(zip(dst.tolist(), src.tolist(), strict=True)) == expected  # both directions
    attr = graph.edge_attr.numpy()
    assert np.allclose(attr[:, :3], x[src] - x[dst], atol=1e-6)
    assert np.allclose(attr[:, 3], np.linalg.norm(x[src] - x[dst], axis=1), atol=1e-6)
    assert attr[:, 3].max() <= PAPER.radius + 1e-7


def test_scaling_the_cloth_up_spreads_the_same_number_of_points_thinner(dg):
    small_points, small = _graph(*dg.square_cloth(60))
    large_points, large = _graph(*dg.square_cloth(120))
    assert len(small_points) == len(large_points) == 200
    ratio = np.ptp(large.x.numpy()[:, :2], 0) / np.ptp(small.x.numpy()[:, :2], 0)
    assert np.allclose(ratio, 2.0, rtol=0.1)  # twice the side, twice the extent
    # the radius is metric: four times the area gives each point about a quarter of the
    # neighbours
    degree = large.edge_index.shape[1] / small.edge_index.shape[1]
    assert 0.15 < degree < 0.4


def test_fewer_valid_points_than_200_give_a_smaller_graph(dg):
    depth, mask = dg.square_cloth(30)  # about 9 x 9 voxels
    points, graph = _graph(depth, mask)
    assert 0 < len(points) < 200
    assert graph.x.shape[0] == len(points) == int(graph.valid.sum())
    assert graph.edge_index.max() < len(points)
    empty = graph_points(depth, np.zeros_like(mask), Camera(), PAPER.voxel_size, 200)
    assert len(empty) == 200  # no cloth: the table's points, not a crash
    assert len(farthest_points(points, 500)) == len(points)
