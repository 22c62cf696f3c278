"""SoftGym cached (configs, states) pickles import as harness cloths, and settle."""

from __future__ import annotations

import numpy as np
import pytest

from harness.compat.softgym.cached_states import (
    cloth_size,
    load_cached_states,
    resample,
    start_positions,
    starts_from,
)
from harness.compat.softgym.conversions import flex_to_world
from harness.compat.softgym.scene import Scene
from harness.sim.config import get_preset


def test_hand_built_pickle_imports_and_settles(cached_pickle) -> None:
    starts = load_cached_states(cached_pickle)
    assert [cloth_size(s.config) for s in starts] == [(41, 41), (45, 33)]
    scene = Scene("tiny")
    for start in starts:
        mesh, positions = start_positions(start, get_preset("tiny"))
        particles = flex_to_world(np.asarray(start.state["particle_pos"]).reshape(-1, 4))
        dimx, dimy = cloth_size(start.config)
        # the corners (keypoints 0, 2, 6, 8) are SoftGym's corner particles
        theirs = particles[[0, dimx - 1, dimx * (dimy - 1), dimx * dimy - 1]]
        ours = positions[mesh.keypoints[[0, 2, 6, 8]]]
        assert np.allclose(ours[:, :2], theirs[:, :2], atol=1e-6)
        scene.load(start)
        settled = scene.sim.positions()
        assert np.abs(settled - positions).max() < 0.01  # a flat cloth stays where it was
        assert settled[:, 2].max() < 0.01
    scene.close()


def test_resample_is_exact_on_a_linear_grid() -> None:
    rows, cols = np.meshgrid(np.arange(5.0), np.arange(7.0), indexing="ij")
    grid = np.stack([cols, rows, cols + rows], axis=-1)
    out = resample(grid, (3, 4)).reshape(3, 4, 3)
    assert np.allclose(out[..., 0], np.linspace(0, 6, 4)[None, :])
    assert np.allclose(out[..., 1], np.linspace(0, 4, 3)[:, None])


def test_bad_caches_get_one_line_errors(make_start) -> None:
    config, state = make_start(11, 9)
    with pytest.raises(ValueError, match="not a SoftGym cache"):
        starts_from({"nothing": 1})
    with pytest.raises(ValueError, match="2 configs but 1 states"):
        starts_from(([config, config], [state]))
    with pytest.raises(ValueError, match=r"no 'ClothSize'.*CLOTH3D"):
        cloth_size({"cloth_type": 0})
    bad = dict(state, particle_pos=np.zeros(4 * 10, np.float32))
    with pytest.raises(ValueError, match="10 particles but ClothSize"):
        start_positions(starts_from(([config], [bad]))[0], get_preset("tiny"))
