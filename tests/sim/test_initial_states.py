import numpy as np

from harness.sim.initial_states import InitialStateSpec, cache_key, settled_initial_state
from harness.sim.reference_episodes import tiny


def test_settled_state_is_cached_and_keyed_by_parameters(tmp_path):
    config = tiny()
    spec = InitialStateSpec("square", 0.3, 0.3, rotation_deg=15.0, shift=(0.01, -0.02))
    mesh = settled_initial_state(spec, config, tmp_path)
    files = list(tmp_path.glob("*.npz"))
    assert [f.stem for f in files] == [cache_key(spec, config)]
    again = settled_initial_state(spec, config, tmp_path)
    assert np.array_equal(mesh.vertices, again.vertices)
    placed = spec.placed_mesh(config)
    assert np.abs(mesh.vertices[:, :2] - placed.vertices[:, :2]).max() < 5e-3
    other = InitialStateSpec("square", 0.3, 0.3, rotation_deg=16.0, shift=(0.01, -0.02))
    assert cache_key(other, config) != cache_key(spec, config)
    assert cache_key(spec, config.replace(friction=1.0)) != cache_key(spec, config)
