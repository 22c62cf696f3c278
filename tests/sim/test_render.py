"""Rendered frames agree with the camera model: masks, metric depth, pixel <-> world."""

import numpy as np
import pytest

from harness.camera import Camera
from harness.sim.protocol import GripperMove, PickPlaceParams
from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.reference_episodes import keypoint, square, tiny


def mask_area(frame, camera: Camera) -> float:
    """Cloth area seen: pixel count times the pixel footprint at the cloth's depth."""
    depth = float(np.median(frame.depth[frame.mask]))
    return float(frame.mask.sum()) * (depth / camera.focal_px) ** 2


@pytest.fixture(scope="module")
def scene():
    config = tiny()
    mesh = square(config, rotation_deg=20.0)
    sim = PyBulletClothSim(config)
    sim.load_cloth(mesh, appearance_seed=3)
    sim.settle()
    yield sim, mesh
    sim.close()


def test_frame_types_and_sizes(scene):
    sim, _ = scene
    for size in (224, 384):
        frame = sim.render(Camera(width=size, height=size))
        assert frame.rgb.shape == (size, size, 3) and frame.rgb.dtype == np.uint8
        assert frame.depth.shape == (size, size) and frame.depth.dtype == np.float32
        assert frame.mask.shape == (size, size) and frame.mask.dtype == bool
        assert 0.1 < frame.mask.mean() < 0.6


def test_flat_mask_area_matches_cloth_area(scene):
    sim, mesh = scene
    camera = Camera()
    assert mask_area(sim.render(camera), camera) == pytest.approx(mesh.area(), rel=0.05)


def test_depth_is_metric_and_vertices_project_onto_the_cloth(scene):
    sim, mesh = scene
    camera = Camera()
    frame = sim.render(camera)
    assert float(frame.depth[~frame.mask].max()) == pytest.approx(camera.eye_height, abs=1e-3)
    x = sim.positions()
    interior = np.ones(mesh.num_vertices, bool)
    ny, nx = mesh.metadata["grid_shape"]
    grid = interior.reshape(ny, nx)
    grid[0], grid[-1], grid[:, 0], grid[:, -1] = False, False, False, False
    uv = np.floor(camera.world_to_pixel(x[interior])).astype(int)
    assert frame.mask[uv[:, 1], uv[:, 0]].all()
    np.testing.assert_allclose(frame.depth[uv[:, 1], uv[:, 0]],
                               camera.eye_height - x[interior, 2], atol=2e-3)
    # direction words: world (-x, +y) is the image's top left
    u, v = camera.world_to_pixel(keypoint(mesh, x, "top_left"))
    assert u < camera.width / 2 and v < camera.height / 2


def test_pixel_world_pixel_round_trip_on_rendered_depth(scene):
    sim, _ = scene
    camera = Camera(width=384, height=384)
    frame = sim.render(camera)
    rows, cols = np.nonzero(frame.mask)
    pixels = np.stack([cols + 0.5, rows + 0.5], axis=1)
    world = camera.pixel_to_world(pixels, frame.depth)
    assert np.abs(world[:, 2]).max() < 5e-3  # on the flat cloth
    assert np.abs(camera.world_to_pixel(world) - pixels).max() < 1.0


def test_mask_area_roughly_halves_after_a_half_fold():
    config = tiny()
    mesh = square(config)
    camera = Camera()
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh)
        sim.settle()
        before = mask_area(sim.render(camera), camera)
        x = sim.positions()
        moves = [GripperMove(tuple(keypoint(mesh, x, f"bottom_{s}")),
                             tuple(keypoint(mesh, x, f"top_{s}"))) for s in ("left", "right")]
        sim.pick_and_place(moves, PickPlaceParams())
        after = mask_area(sim.render(camera), camera)
    assert 0.4 < after / before < 0.65


def test_appearance_is_seeded(scene):
    sim, mesh = scene
    camera = Camera()
    a = sim.render(camera).rgb
    assert np.array_equal(a, sim.render(camera).rgb)
    with PyBulletClothSim(tiny()) as other:
        other.load_cloth(mesh, appearance_seed=4)
        b = other.render(camera).rgb
    assert not np.array_equal(a, b)
