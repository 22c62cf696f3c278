"""Deng et al.'s generate_configs.py and eval.py (language_deformable), in their style,
with the imports changed (and NumPy 2's `np.alltrue` -> `np.all`, `np.int` -> `int`;
docs/softgym.md), on the tiny preset.

Before:
    import pyflex
    from softgym.utils.pyflex_utils import center_object
    from softgym.envs.flex_utils import update_camera, get_state, set_square_scene, ...
    from softgym.envs.cloth_env import ClothEnv
    from utils.visual import get_world_coord_from_pixel, nearest_to_mask, ...
After: the imports below.
"""

from __future__ import annotations

import pickle
from copy import deepcopy

import numpy as np
import pytest

from harness.compat.softgym import pyflex
from harness.compat.softgym.cloth_env import ClothEnv
from harness.compat.softgym.flex_utils import (
    get_current_covered_area,
    get_state,
    rotate_particles,
    set_square_scene,
    update_camera,
)
from harness.compat.softgym.pyflex_utils import center_object
from harness.compat.softgym.visual import (
    action_viz,
    get_matrix_world_to_camera,
    get_pixel_coord_from_world,
    get_world_coord_from_pixel,
    get_world_coords_from_pixels,
    nearest_to_mask,
)
from tasks import get_task, list_tasks

FLAT_TASKS = [t for t in list_tasks()
              if get_task(t).plan("train", 0).cloth.kind in ("square", "rectangle")]


def get_square_default_config() -> dict:
    cam_pos, cam_angle = np.array([0, 1.0, 0]), np.array([0 * np.pi, -90 / 180.0 * np.pi, 0])
    return {"ClothPos": [0, 0, 0], "ClothSize": [55, 55], "ClothStiff": [2.0, 0.5, 1.0],
            "mass": 0.5, "camera_name": "default_camera",
            "camera_params": {"default_camera": {"pos": cam_pos, "angle": cam_angle,
                                                 "width": 720, "height": 720}},
            "flip_mesh": 0}


def generate_square_configs(cloth_dimx: int, cloth_dimy: int) -> tuple[dict, dict]:
    """Their generate_square_configs, line for line but for np.alltrue."""
    max_wait_step, stable_vel_threshold = 1000, 0.2
    config = deepcopy(get_square_default_config())
    config["ClothSize"] = [cloth_dimx, cloth_dimy]
    set_square_scene(config)
    update_camera(config["camera_params"], config["camera_name"])
    pos = pyflex.get_positions().reshape(-1, 4)
    pos[:, :3] -= np.mean(pos, axis=0)[:3]
    pos[:, 1] = 0.005
    pos[:, 3] = 1
    pyflex.set_positions(pos.flatten())
    pyflex.set_velocities(np.zeros_like(pos))
    for _ in range(5):
        pyflex.step()
    for _ in range(max_wait_step):
        pyflex.step()
        if np.all(np.abs(pyflex.get_velocities()) < stable_vel_threshold):
            break
    max_area = get_current_covered_area()
    state = get_state(config["camera_params"])
    state["max_area"] = max_area
    center_object()
    return deepcopy(config), deepcopy(state)


def test_generate_configs_then_their_demo_loop(tmp_path) -> None:
    pyflex.init(True, True, 720, 720, sim_preset="tiny")
    configs, states = [], []
    for dimx, dimy in ((45, 45), (50, 40)):  # Square, then Rectangular
        config, state = generate_square_configs(dimx, dimy)
        configs.append(config)
        states.append(state)
    assert states[1]["particle_pos"].shape == (4 * 50 * 40,)  # on their grid
    assert states[0]["max_area"] == pytest.approx((44 * 0.00625) ** 2, rel=0.25)
    path = tmp_path / "Square.pkl"
    with open(path, "wb+") as f:
        pickle.dump({"configs": configs, "states": states}, f)
    # generate_demo_fold.py's start of an episode, on the file just written
    env = ClothEnv(gui=False, cloth3d=False, dump_visualizations=False, sim_preset="tiny")
    with open(path, "rb") as f:
        config_data = pickle.load(f)
    for config, state in zip(config_data["configs"], config_data["states"], strict=True):
        env.reset(config=config, state=state)
        keypoints = env.get_keypoints(env.get_square_keypoints_idx())
        dimx, dimy = config["ClothSize"]
        extent = keypoints[8] - keypoints[0]  # bottom right minus top left, FleX x and z
        assert extent[[0, 2]] == pytest.approx([(dimx - 1) * 0.00625, (dimy - 1) * 0.00625],
                                               abs=0.02)
        env.pick_and_place_single(keypoints[0].copy(), keypoints[4].copy())
    env.close()


def get_mask(depth: np.ndarray) -> np.ndarray:
    """Their agent's mask (Policy/agent.py), as written."""
    mask = depth.copy()
    mask[mask > 0.996] = 0
    mask[mask != 0] = 1
    return mask


@pytest.mark.parametrize("task", FLAT_TASKS)
def test_eval_loop_with_their_agent_helpers(task, make_task_start) -> None:
    """eval.py's model branch with AgentDepth's pixel handling; a seeded heat map in
    place of their network."""
    rng = np.random.default_rng(0)
    env = ClothEnv(gui=False, cloth3d=False, dump_visualizations=False, sim_preset="tiny")
    config, state = make_task_start(task)
    env.reset(config=config, state=state)
    rotate_particles([0, 10.0, 0])
    rgb, depth = env.render_image()
    for _ in range(2):
        pickmap = rng.random(depth.shape)
        pick_pixel = np.array(np.unravel_index(pickmap.argmax(), pickmap.shape))
        pick_pixel_mask = nearest_to_mask(pick_pixel[0], pick_pixel[1], get_mask(depth))
        pick_pixel[0], pick_pixel[1] = pick_pixel_mask[1], pick_pixel_mask[0]
        place_pixel = np.array([depth.shape[1] // 2, depth.shape[0] // 2])
        pick_pos = get_world_coord_from_pixel(pick_pixel, depth, env.camera_params)
        place_pos = get_world_coord_from_pixel(place_pixel, depth, env.camera_params)
        # their reading is transposed (depth[u, v]), so the height may be the ground's
        assert -1e-6 <= pick_pos[1] < 0.05 and get_mask(depth)[pick_pixel[1], pick_pixel[0]]
        env.pick_and_place_single(pick_pos.copy(), place_pos.copy())
        rgb, depth = env.render_image()
        action_viz(rgb, pick_pixel, place_pixel)
        assert get_mask(depth).sum() > 0
    env.close()


def test_their_camera_matrices_agree_with_their_projection() -> None:
    params = get_square_default_config()["camera_params"]
    m = get_matrix_world_to_camera(params)
    point = np.array([0.07, 0.01, -0.11])
    cam = m @ np.append(point, 1.0)
    f = 0.5 * 224 / np.tan(np.deg2rad(45) / 2)
    assert np.allclose(cam[:2] * f / cam[2] + 112, get_pixel_coord_from_world(
        point, (224, 224), params))
    depth = np.full((224, 224), 0.99, np.float32)
    world = get_world_coords_from_pixels(depth, params)
    assert world.shape == (224, 224, 4) and np.allclose(world[..., 1], 0.01)
    assert np.allclose(get_pixel_coord_from_world(world[40, 150, :3], (224, 224), params),
                       [150, 40])
    with pytest.raises(ValueError, match="no cloth pixel"):
        nearest_to_mask(3, 4, np.zeros((8, 8)))


def test_render_cloth_and_their_state_round_trip(make_task_start) -> None:
    from harness.compat.softgym.flex_utils import set_state

    env = ClothEnv(gui=False, cloth3d=False, sim_preset="tiny")
    env.reset(*make_task_start("corner"))
    rgb, depth = pyflex.render_cloth()  # SoftGym's examples' show_depth
    rgb = rgb.reshape((720, 720, 4))[::-1, :, :3]
    depth = depth.reshape(720, 720)[::-1]
    depth[depth > 5] = 0
    cloth = env.scene.render(720).mask
    assert np.array_equal(depth > 0, cloth) and not rgb[~cloth].any()
    before = pyflex.get_positions().reshape(-1, 4)[:, :3]
    state = get_state(env.camera_params)
    assert state["particle_pos"].size == 4 * np.prod(env.current_config["source_ClothSize"])
    set_state(state)  # their grid, resampled back onto ours
    after = pyflex.get_positions().reshape(-1, 4)[:, :3]
    assert np.abs(after - before).max() < 1e-3
    env.close()
