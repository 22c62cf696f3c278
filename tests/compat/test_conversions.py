"""The one conversions module: frames, particle layout, camera, pixels, depth, speeds."""

from __future__ import annotations

import numpy as np
import pytest

from harness.camera import Camera
from harness.compat.softgym import conversions as cv


def softgym_project(point: np.ndarray, size: int, eye: float = 1.0) -> np.ndarray:
    """SoftGym's projection for its straight-down camera, re-derived by hand: the camera at
    (0, eye, 0) looking down -y has camera axes x -> x, y -> z, optical axis -> -y."""
    x, y, z = point
    depth = eye - y
    f = size / (2 * np.tan(np.deg2rad(45) / 2))
    return np.array([x * f / depth + size / 2, z * f / depth + size / 2])


def test_frames_round_trip_and_axes() -> None:
    p = np.array([[0.1, 0.2, 0.3], [-0.4, 0.05, 0.0]])
    assert np.allclose(cv.flex_to_world(p), [[0.1, -0.3, 0.2], [-0.4, 0.0, 0.05]])
    assert np.allclose(cv.world_to_flex(cv.flex_to_world(p)), p)


def test_vertical_rotation_keeps_its_sign() -> None:
    """SoftGym's rotation about +y by a is ours about +z by a (both frames right-handed)."""
    a = np.deg2rad(30.0)
    flex_rot = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    p = np.array([0.2, 0.01, -0.1])
    assert np.allclose(cv.flex_to_world(flex_rot @ p),
                       cv.vertical_rotation_deg(30.0) @ cv.flex_to_world(p))


def test_particle_layout_is_pyflex_s() -> None:
    x = np.array([[0.1, -0.2, 0.003], [0.0, 0.1, 0.2]])
    flat = cv.world_to_particles(x, 2.5)
    assert flat.dtype == np.float32 and flat.shape == (8,)
    # heights reported where FleX rests a cloth (conversions.py, "Heights")
    assert np.allclose(flat.reshape(-1, 4)[0], [0.1, 0.003 + cv.FLEX_HEIGHT_LIFT, 0.2, 2.5])
    assert np.allclose(cv.particles_to_world(flat), x, atol=1e-7)
    with pytest.raises(ValueError, match="N x 4"):
        cv.particles_to_world(np.zeros(7))


def test_pixels_project_as_softgym() -> None:
    camera = cv.camera_from_params(cv.softgym_camera_params(Camera()), 224)
    for point in ([0.1, 0.0, -0.05], [-0.12, 0.03, 0.14]):
        assert np.allclose(cv.softgym_pixel_from_world(np.array(point), camera),
                           softgym_project(np.array(point), 224))


def test_world_from_pixel_reads_depth_transposed_or_ours() -> None:
    camera = Camera()
    depth = np.ones((224, 224), np.float32)
    depth[30, 100] = 0.9  # row 30, column 100
    assert cv.softgym_depth_at(depth, np.array([30.0, 100.0])) == pytest.approx(0.9)
    assert cv.harness_depth_at(depth, np.array([100.0, 30.0])) == pytest.approx(0.9)
    theirs = cv.softgym_world_from_pixel(np.array([30.0, 100.0]), depth, camera)
    ours = cv.softgym_world_from_pixel(np.array([100.0, 30.0]), depth, camera,
                                       transposed=False)
    assert theirs[1] == pytest.approx(0.1) and ours[1] == pytest.approx(0.1)
    back = cv.softgym_pixel_from_world(ours, camera)
    assert np.allclose(back, [100.0, 30.0])


def test_camera_params_validation() -> None:
    params = cv.softgym_camera_params(Camera(eye_height=0.65))
    assert cv.camera_from_params(params, 224).eye_height == pytest.approx(0.65)
    tilted = {"default_camera": {"pos": [0, 0.82, 0.82], "angle": [0, -np.pi / 4, 0]}}
    with pytest.raises(ValueError, match=r"camera position .* valid: \[0, h, 0\]"):
        cv.camera_from_params(tilted, 224)


def test_depth_uint8_and_mask_and_speed() -> None:
    depth = np.array([[0.999, 1.0], [0.5, 1.2]])
    d8 = cv.depth_to_uint8(depth)
    assert d8.dtype == np.uint8 and d8.tolist() == [[254, 255], [127, 255]]
    assert np.allclose(cv.depth_from_uint8(d8), d8 / 255.0)
    assert cv.mask_from_uint8_depth(d8).tolist() == [[True, False], [True, False]]
    assert cv.speed_scale(0.006) == pytest.approx(1.2)
    with pytest.raises(ValueError, match="must be > 0"):
        cv.speed_scale(0.0)
