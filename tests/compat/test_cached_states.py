"""SoftGym cached (configs, states) pickles import as harness cloths, and settle."""

from __future__ import annotations

import os
import pickle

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


def test_a_numpy_1_cache_with_numpy_scalars_loads(tmp_path, make_start) -> None:
    """SoftGym's own caches: written by NumPy 1 (`numpy.core` globals, protocol 3, the
    default of its Python 3.6), ClothSize of np.random.randint's NumPy ints."""
    config, state = make_start(11, 9)
    config = dict(config, ClothSize=[np.int64(11), np.int64(9)], mass=np.float64(0.5))
    raw = pickle.dumps(([config], [state]), protocol=3).replace(b"numpy._core.", b"numpy.core.")
    assert b"cnumpy.core.multiarray\nscalar\n" in raw and b"numpy._core" not in raw
    path = tmp_path / "cloth_fold_init_states.pkl"
    path.write_bytes(raw)
    (start,) = load_cached_states(path)
    assert cloth_size(start.config) == (11, 9)
    assert np.array_equal(start.state["particle_pos"], state["particle_pos"])
    mesh, positions = start_positions(start, get_preset("tiny"))
    assert positions.shape == (mesh.vertices.shape[0], 3)


class _Touch:
    def __init__(self, path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return os.system, (f"touch {self.path}",)


def test_a_crafted_cache_is_refused_before_it_runs(tmp_path, make_start) -> None:
    config, state = make_start(11, 9)
    marker = tmp_path / "pwned"
    path = tmp_path / "cloth_fold_init_states.pkl"
    path.write_bytes(pickle.dumps(([config], [dict(state, extra=_Touch(marker))])))
    with pytest.raises(ValueError) as info:
        load_cached_states(path)
    assert not marker.exists()
    system = f"{os.system.__module__}.system"  # posix.system on Linux and macOS
    assert str(info.value) == (f"{path}: refused to load pickle: it asks for {system}, which "
                               "a SoftGym cache of initial states never holds (allowed: numpy "
                               "arrays, dtypes and built-in containers)")
    path.write_text("configs, states\n")
    with pytest.raises(ValueError, match=r"^\S+: not a readable pickle \(.*\); expected a "
                                         r"SoftGym cache of initial states$"):
        load_cached_states(path)
