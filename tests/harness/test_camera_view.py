"""Every task's cloth, at any drawn size, rotation and shift, is inside the camera's view."""

from __future__ import annotations

import numpy as np
import pytest

from harness.camera import Camera
from harness.sim.garments import make_cloth_mesh
from harness.sim.mesh import placed
from tasks import SPLITS, get_task, list_tasks


@pytest.mark.parametrize("task", list_tasks())
def test_initial_cloth_is_inside_the_default_view(task):
    camera = Camera()
    for split in SPLITS:
        for seed in range(40):
            c = get_task(task).plan(split, seed).cloth
            mesh = placed(make_cloth_mesh(c.kind, c.width_m, c.height_m, 9), c.rotation_deg,
                          c.shift_m)
            uv = camera.world_to_pixel(mesh.vertices)
            assert np.all(uv >= 2) and np.all(uv <= camera.width - 2), (split, seed, c)
