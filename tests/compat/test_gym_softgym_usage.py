"""SoftGym's gym env as their scripts drive it (examples/random_env.py): their constructor
keywords, `action_space.sample()`, `observation_space`, `reset()`, and
`step(action, record_continuous_video=..., img_size=...)`; tiny preset."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from harness.compat.softgym.gym_env import ClothFoldEnv, normalize

#: ClothFold's env_arg_dict entry as random_env.py completes it (softgym/registered_env.py);
#: action_mode "picker" is theirs, "pickerpickplace" is Deng's.
RANDOM_ENV_KWARGS = {"observation_mode": "cam_rgb", "action_mode": "pickerpickplace",
                     "num_picker": 2, "render": True, "headless": True, "horizon": 2,
                     "action_repeat": 1, "render_mode": "cloth", "num_variations": 1,
                     "use_cached_states": True, "save_cached_states": False,
                     "deterministic": False, "camera_name": "default_camera",
                     "camera_width": 64, "camera_height": 64}


def test_random_env_loop(cached_pickle) -> None:
    with pytest.warns(UserWarning, match="render=True is ignored"):
        env = normalize(ClothFoldEnv(cached_states_path=str(cached_pickle), sim_preset="tiny",
                                     **RANDOM_ENV_KWARGS))
    assert env.num_variations == 1 and len(env.cached_configs) == 1
    assert env.observation_space.shape == (64, 64, 3)
    obs = env.reset()
    assert obs.shape == env.observation_space.shape
    frames = []
    for _ in range(env.horizon):
        action = env.action_space.sample()
        assert action.shape == (8,) and np.all(np.abs(action) <= 1)
        obs, reward, done, info = env.step(action, record_continuous_video=True, img_size=32)
        frames.extend(info["flex_env_recorded_frames"])
        assert np.isfinite(reward) and obs.shape == (64, 64, 3)
    assert done and len(frames) == 2 and frames[0].shape == (32, 32, 3)
    _, _, _, info = env.step(env.action_space.sample())
    assert "flex_env_recorded_frames" not in info
    env.close()


def test_their_picker_action_mode(cached_pickle) -> None:
    env = ClothFoldEnv(cached_pickle, observation_mode="key_point", action_mode="picker",
                       num_picker=1, horizon=1, sim_preset="tiny")
    assert env.action_repeat == 8  # FlexEnv's default
    assert np.allclose(env.action_space.high, [0.01, 0.01, 0.01, 1.0])
    assert env.observation_space.shape == (15,)
    env.reset(config_id=0)
    before = env.action_tool.positions.copy()
    _, _, done, _ = env.step(np.array([0.01, 0.0, -0.01, 0.0]))  # a move, holding nothing
    assert done
    np.testing.assert_allclose(env.action_tool.positions - before, [[0.08, 0.0, -0.08]])
    env.close()


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"action_mode": "sawyer"}, "action_mode 'sawyer' is not supported; valid: "),
    ({"use_cached_states": False}, "use_cached_states=False is not supported"),
    ({"num_variations": 1000}, "num_variations 1000 is not available; valid: 1..2"),
    ({"camera_name": "side"}, "camera_name 'side' is not supported"),
    ({"observation_mod": "cam_rgb"}, "unknown ClothFoldEnv argument 'observation_mod'"),
])
def test_softgym_arguments_refused_in_one_line(cached_pickle, kwargs, message) -> None:
    with pytest.raises(ValueError, match=message) as info:
        ClothFoldEnv(cached_pickle, sim_preset="tiny", **kwargs)
    assert "\n" not in str(info.value)


def test_clothfold_cached_state_with_their_camera(cached_pickle, tmp_path) -> None:
    """SoftGym's ClothFold camera (0, 0.82, 0.82), 45 degrees down, in the cached state."""
    with open(cached_pickle, "rb") as handle:
        configs, states = pickle.load(handle)
    theirs = {"default_camera": {"pos": np.array([-0.0, 0.82, 0.82]),
                                 "angle": np.array([0.0, -45 / 180 * np.pi, 0.0]),
                                 "width": 720, "height": 720}}
    for config, state in zip(configs, states, strict=True):
        config["camera_params"] = state["camera_params"] = theirs
    path = tmp_path / "cloth_fold_init_states.pkl"
    with open(path, "wb") as handle:
        pickle.dump((configs, states), handle)
    env = ClothFoldEnv(path, observation_mode="key_point", num_picker=1, horizon=1,
                       sim_preset="tiny")
    with pytest.warns(UserWarning, match=r"0\.82.*rendering straight down"):
        obs = env.reset(config_id=0)
    assert np.all(np.abs(obs[:12].reshape(4, 3)[:, 1]) < 0.01)  # the cloth, on the ground
    pos, angle = env.get_camera_params()
    assert np.allclose(pos, [0, 1, 0]) and np.allclose(angle, [0, -np.pi / 2, 0])
    env.close()
