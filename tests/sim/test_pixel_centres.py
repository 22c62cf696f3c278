"""The renderer draws where the camera model projects: no half-pixel offset.

`harness.camera.Camera` puts pixel centres at index + 0.5; TinyRenderer samples at the
index itself (harness/sim/pybullet_render.py, `projection_matrix`). A small square cloth,
turned 30 degrees so that its edges cross pixels at every phase and the mask's centroid
is not biased by where the edges fall, must render with its mask centroid on the
projection of its particles, away from the image centre where an offset of the principal
point would hide.
"""

import numpy as np
import pytest

from harness.camera import Camera
from harness.sim.garments import make_cloth_mesh
from harness.sim.mesh import placed
from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.reference_episodes import tiny

PLACES = [(0.1, 0.07), (-0.12, 0.05), (0.07, -0.13)]


@pytest.mark.parametrize("size", [224, 720])
@pytest.mark.parametrize("place", PLACES)
def test_marker_centroid_is_its_projection(size, place):
    camera = Camera(width=size, height=size)
    mesh = placed(make_cloth_mesh("square", 0.06, 0.06, 7), 30.0, place)
    with PyBulletClothSim(tiny()) as sim:
        sim.load_cloth(mesh)
        x = sim.positions()
        frame = sim.render(camera)
    rows, cols = np.nonzero(frame.mask)
    rendered = np.array([cols.mean() + 0.5, rows.mean() + 0.5])
    projected = camera.world_to_pixel(x).mean(axis=0)
    assert np.abs(projected - np.array([size / 2, size / 2])).min() > 0.05 * size
    np.testing.assert_allclose(rendered, projected, atol=0.25)
