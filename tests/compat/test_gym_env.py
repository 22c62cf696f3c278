"""The SoftGym gym-style loop (PickerPickPlace actions) on the real simulator, tiny preset."""

from __future__ import annotations

import numpy as np
import pytest

from harness.compat.softgym.gym_env import ClothFoldEnv, normalize


def fold_actions(p_from: np.ndarray, p_to: np.ndarray) -> list[np.ndarray]:
    """SoftGym's pick-place as picker targets: down, pick, lift, across, lower, drop."""
    low, high = 0.05, 0.15
    return [np.array([p_from[0], low, p_from[2], 0.0]),
            np.array([p_from[0], high, p_from[2], 1.0]),
            np.array([p_to[0], high, p_to[2], 1.0]),
            np.array([p_to[0], low, p_to[2], 1.0]),
            np.array([p_to[0], low, p_to[2], 0.0])]


def test_gym_style_fold_loop(cached_pickle) -> None:
    env = ClothFoldEnv(cached_pickle, observation_mode="key_point", num_picker=1, horizon=5,
                       sim_preset="tiny")
    assert env.action_space.shape == (4,)
    obs = env.reset(config_id=1)
    corners = obs[:12].reshape(4, 3)  # SoftGym's key points: p1, p2, p3, p4
    assert np.all(np.abs(corners[:, 1]) < 0.01)  # on the ground, y-up
    p1, p3 = corners[0], corners[2]  # the top-left and top-right corners
    rewards, done, info = [], False, {}
    for action in fold_actions(p1, p3):
        obs, reward, done, info = env.step(action)
        rewards.append(reward)
    assert done and rewards[:4] == [rewards[0]] * 4  # the cloth moves when the picker drops
    moved = obs[:12].reshape(4, 3)[0]
    assert np.linalg.norm(moved[[0, 2]] - p3[[0, 2]]) < 0.06
    assert info["normalized_performance"] > 0.0  # the fold brought the halves together
    state = env.get_state()
    assert state["particle_pos"].shape == (4 * 63,)
    env.set_state(state)  # heights below the collision margin (2 mm) are lifted to it
    assert np.allclose(env.get_state()["particle_pos"], state["particle_pos"], atol=1e-4)
    assert env.get_current_config()["ClothSize"] == [9, 7]
    pos, angle = env.get_camera_params()
    assert np.allclose(pos, [0, 1, 0]) and np.allclose(angle, [0, -np.pi / 2, 0])
    assert env.get_image(64, 48).shape == (48, 64, 3)
    env.close()


def test_normalized_actions_and_bad_input(cached_pickle) -> None:
    env = normalize(ClothFoldEnv(cached_pickle, observation_mode="cam_rgb", num_picker=2,
                                 horizon=1, sim_preset="tiny"))
    assert env.action_space.shape == (8,) and np.all(env.action_space.low == -1)
    obs = env.reset(config_id=0)
    assert obs.shape == (224, 224, 3) and obs.dtype == np.uint8
    obs, _, done, _ = env.step(np.zeros(8))  # both pickers to the middle of their bounds
    assert done
    assert np.allclose(env.action_tool.positions[:, 1], 0.15)
    with pytest.raises(ValueError, match="valid: 8"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError, match=r"config_id 5 out of range; valid: 0\.\.1"):
        env.reset(config_id=5)
    with pytest.raises(ValueError, match="unknown observation_mode 'depth'"):
        ClothFoldEnv(cached_pickle, observation_mode="depth")
    env.close()


def test_gymnasium_make(cached_pickle) -> None:
    gymnasium = pytest.importorskip("gymnasium")
    env = gymnasium.make("harness.compat.softgym.gymnasium_env:SoftGymClothFold-v0",
                         cached_states=cached_pickle, observation_mode="key_point",
                         num_picker=1, horizon=1, sim_preset="tiny")
    obs, info = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and "config_id" in info
    obs, reward, terminated, truncated, _ = env.step(np.array([0.0, 0.1, 0.0, 0.0],
                                                              dtype=np.float32))
    assert not terminated and truncated and isinstance(reward, float)
    env.close()
