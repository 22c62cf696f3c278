"""A script in the style of Deng et al.'s generate_demo_fold.py loop, with its imports
changed and nothing else, run on the real simulator (tiny preset).

Before (SoftGym):
    import pyflex
    from softgym.envs.cloth_env import ClothEnv
    from softgym.envs.flex_utils import move_to_pos, rotate_particles
    from utils.visual import get_pixel_coord_from_world
After: the four lines below. (Their imageio.imwrite is PIL here only because imageio is
not a dependency of the harness itself; the softgym extra installs it.)
"""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest
from PIL import Image

from harness.compat.softgym import pyflex
from harness.compat.softgym.cloth_env import ClothEnv
from harness.compat.softgym.flex_utils import move_to_pos, rotate_particles
from harness.compat.softgym.visual import get_pixel_coord_from_world


def _imwrite(path: str, image: np.ndarray) -> None:
    Image.fromarray(image).save(path)


def generate_demos(cached_path, save_root, num_demonstrations, pick_idxs, place_idxs, gammas):
    """Their loop: reset on a cached start, randomise the pose, then per action read the
    keypoints, pick and place, render and save; info.pkl with the pixels."""
    env = ClothEnv(gui=False, cloth3d=False, dump_visualizations=False, pick_speed=5e-3,
                   move_speed=5e-3, place_speed=5e-3, lift_height=0.1, sim_preset="tiny")
    with open(cached_path, "rb") as f:
        config_data = pickle.load(f)
    configs, states = config_data["configs"], config_data["states"]
    for i in range(num_demonstrations):
        env.reset(config=configs[i], state=states[i])
        keypoints_index = env.get_square_keypoints_idx()
        rotate_particles([0, 10.0, 0])
        move_to_pos([0.01, 0, -0.01])
        for _ in range(300):
            pyflex.step()
            if np.all(np.abs(pyflex.get_velocities()) < 0.2):
                break
        root = os.path.join(save_root, str(i))
        os.makedirs(os.path.join(root, "rgb"), exist_ok=True)
        os.makedirs(os.path.join(root, "depth"), exist_ok=True)
        rgb, depth = env.render_image()
        _imwrite(os.path.join(root, "rgb", "0.png"), rgb)
        depth = (depth * 255).astype(np.uint8)
        _imwrite(os.path.join(root, "depth", "0.png"), depth)
        pick_pixels, place_pixels = [], []
        for a, (pick_idx, place_idx, gamma) in enumerate(
                zip(pick_idxs, place_idxs, gammas, strict=True)):
            keypoints_pos = env.get_keypoints(keypoints_index)
            pick_pos = keypoints_pos[pick_idx]
            place_pos = pick_pos + gamma * (keypoints_pos[place_idx] - pick_pos)
            pick_pixels.append(get_pixel_coord_from_world(pick_pos, depth.shape,
                                                          env.camera_params))
            place_pixels.append(get_pixel_coord_from_world(place_pos, depth.shape,
                                                           env.camera_params))
            env.pick_and_place_single(pick_pos.copy(), place_pos.copy())
            rgb, depth = env.render_image()
            _imwrite(os.path.join(root, "rgb", f"{a + 1}.png"), rgb)
            depth = (depth * 255).astype(np.uint8)
            _imwrite(os.path.join(root, "depth", f"{a + 1}.png"), depth)
        with open(os.path.join(root, "info.pkl"), "wb+") as f:
            pickle.dump({"pick": pick_pixels, "place": place_pixels}, f)
    return env


def test_generate_demo_fold_style_script(tmp_path, make_start) -> None:
    configs, states = zip(*[make_start(41, 41, 15.0)], strict=True)
    cached = tmp_path / "Square.pkl"
    with open(cached, "wb") as f:  # Deng's cache layout: a dict of configs and states
        pickle.dump({"configs": list(configs), "states": list(states)}, f)
    # corner fold: bottom-right (8) to 0.9 of the way to the centre (4), then top-left (0)
    env = generate_demos(cached, str(tmp_path / "raw"), 1, [8, 0], [4, 4], [0.9, 0.9])
    root = tmp_path / "raw" / "0"
    assert sorted(os.listdir(root / "rgb")) == ["0.png", "1.png", "2.png"]
    with open(root / "info.pkl", "rb") as f:
        info = pickle.load(f)
    assert len(info["pick"]) == 2 and info["pick"][0].shape == (2,)
    assert all(0 <= c < 224 for p in info["pick"] + info["place"] for c in p)
    # the folded corners ended near their targets, on top of the cloth
    kp = env.get_keypoints(env.get_square_keypoints_idx())
    assert np.linalg.norm(kp[8] - kp[4]) < 0.06 and np.linalg.norm(kp[0] - kp[4]) < 0.06
    positions = pyflex.get_positions().reshape(-1, 4)
    assert positions.shape == (81, 4) and np.all(positions[:, 3] > 0)
    assert env.current_config["source_ClothSize"] == [41, 41]
    depth = np.asarray(Image.open(root / "depth" / "2.png"))
    assert depth.dtype == np.uint8 and depth.max() >= 254 and (depth < depth.max()).any()
    env.close()


def test_cloth_env_refuses_what_it_cannot_do(make_start) -> None:
    with pytest.raises(ValueError, match=r"cloth3d=True .* valid: cloth3d=False"):
        ClothEnv()
    with pytest.raises(ValueError, match="gui=True"):
        ClothEnv(gui=True, cloth3d=False)
    env = ClothEnv(cloth3d=False, sim_preset="tiny")
    with pytest.raises(ValueError, match="unknown reset option 'speed'; valid: pick_speed"):
        env.reset(*make_start(21, 21), speed=1.0)
    with pytest.raises(NotImplementedError, match="pick_and_fling"):
        env.pick_and_fling([0, 0, 0], [0, 0, 0])
    env.close()
