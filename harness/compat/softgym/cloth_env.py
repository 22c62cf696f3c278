"""Deng et al.'s `ClothEnv` (language_deformable, softgym/envs/cloth_env.py) on our physics.

Same constructor arguments, method names and conventions: `reset(config, state)`,
`pick_and_place_single(pick_pos, place_pos)` / `pick_and_place_dual(...)` in SoftGym's
y-up world coordinates (the height overwritten with the grasp height, the argument lists
changed in place as theirs are), `render_image()` -> (RGB uint8, metric depth float32) at
`render_dim`, `get_keypoints(indices)`, `get_square_keypoints_idx()`, `camera_params`,
`current_config`, `action_tool.picker_radius`. A script written against theirs runs with
its imports changed (docs/softgym.md; tests/compat/test_cloth_env_script.py).

What differs, and why:
- the cloth is the harness's coarser grid (the sim preset's resolution), so particle
  indices, `current_config["ClothSize"]` and `get_positions()` describe that grid (the
  original size is kept as `current_config["source_ClothSize"]`);
- a primitive is the harness's pick-and-place (Deng's picker: the vertex nearest the
  picker centre, up, across, down); the place point's height is the cloth under it, as
  for every method of the harness; `lift_height` is passed as the harness's task
  protocol passes Deng's lift heights (tasks/unimanual.py), and `move_speed` scales the
  gripper speed as the protocol does (conversions.speed_scale);
- fling and pick-and-drop, CLOTH3D garments and the GUI are not supported.
"""

from __future__ import annotations

from collections.abc import Mapping
from copy import deepcopy
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from harness.compat.softgym.cached_states import SoftGymStart
from harness.compat.softgym.conversions import (
    PARTICLE_RADIUS,
    flex_to_world,
    speed_scale,
    world_to_flex,
)
from harness.compat.softgym.picker import PickerPickPlace
from harness.compat.softgym.scene import Scene
from harness.sim.protocol import PickPlaceParams

_SPEED_KEYS = ("pick_speed", "move_speed", "place_speed", "lift_height", "fling_speed")


class ClothEnv:
    """Deng et al.'s ClothEnv API; `sim_preset` picks the harness simulator preset."""

    def __init__(self, gui: bool = False, dump_visualizations: bool = False,
                 cloth3d: bool = True, pick_speed: float = 5e-3, move_speed: float = 5e-3,
                 place_speed: float = 5e-3, lift_height: float = 0.1,
                 fling_speed: float = 8e-3, render_dim: int = 224,
                 particle_radius: float = PARTICLE_RADIUS, sim_preset: str = "default") -> None:
        if gui:
            raise ValueError("gui=True is not supported (the harness simulator is headless); "
                             "valid: gui=False")
        if cloth3d:
            raise ValueError("cloth3d=True (CLOTH3D garments) is not supported; valid: "
                             "cloth3d=False (square and rectangular cloths)")
        self.gui, self.cloth3d = gui, cloth3d
        self.dump_visualizations = dump_visualizations
        self.frames: list[np.ndarray] = []
        self.grasp_states = [False, False]
        self.particle_radius = particle_radius
        self.image_dim = render_dim
        self.scene = Scene(sim_preset, render_dim)
        self.action_tool = PickerPickPlace(num_picker=2, particle_radius=particle_radius,
                                           picker_threshold=0.005,
                                           picker_low=(-10.0, 0.0, -10.0),
                                           picker_high=(10.0, 10.0, 10.0))
        self.grasp_height = self.action_tool.picker_radius
        self.reset_pos = [[0.5, 0.2, 0.5], [-0.5, 0.2, 0.5]]
        self.default_pos = [-0.5, 0.2, 0.5]
        self.pick_speed, self.move_speed, self.place_speed = pick_speed, move_speed, place_speed
        self.lift_height, self.fling_speed = lift_height, fling_speed
        self.current_config: dict[str, Any] = {}
        self.camera_params: dict[str, Any] = {}
        self.max_area: float | None = None

    # --------------------------------------------------------------------- reset
    def reset(self, config: Mapping[str, Any], state: Mapping[str, Any],
              **kwargs: float) -> None:
        """Load the cached (config, state); keyword speeds override the constructor's."""
        bad = sorted(set(kwargs) - set(_SPEED_KEYS))
        if bad:
            raise ValueError(f"unknown reset option {bad[0]!r}; valid: {', '.join(_SPEED_KEYS)}")
        self.scene.load(SoftGymStart(config, state))
        self.current_config = deepcopy(self.scene.config)
        self.camera_params = deepcopy(self.scene.camera_params)
        self.action_tool.reset(self.reset_pos[0])
        self.set_grasp(False)
        self.frames = []
        for key, value in kwargs.items():
            setattr(self, key, float(value))
        self.max_area = state.get("max_area")

    def step_simulation(self) -> None:
        self.scene.step()

    def set_grasp(self, grasp: bool) -> None:
        self.grasp_states = [grasp] * len(self.grasp_states)

    # ------------------------------------------------------------------- render
    def render_image(self) -> tuple[np.ndarray, np.ndarray]:
        """(rgb (H, W, 3) uint8, depth (H, W) float32 metres) at `render_dim`."""
        frame = self.scene.render()
        return frame.rgb.copy(), frame.depth.astype(np.float32)

    def render_gif(self, path: str | Path) -> None:
        if not self.frames:
            raise ValueError("no frames to write; pass dump_visualizations=True")
        images = [Image.fromarray(f) for f in self.frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=33, loop=0)

    # --------------------------------------------------------------- primitives
    def _params(self) -> PickPlaceParams:
        base = self.scene.sim_config.gripper_speed
        return PickPlaceParams(lift_height=float(self.lift_height),
                               speed=base * speed_scale(self.move_speed))

    def _at_grasp_height(self, pos: list | np.ndarray) -> np.ndarray:
        pos[1] = self.grasp_height  # theirs overwrites the caller's array too
        return np.asarray(pos, dtype=np.float64).copy()

    def _place(self, pos: list | np.ndarray) -> np.ndarray:
        """The place point on the ground: the simulator releases above the cloth there."""
        world = flex_to_world(self._at_grasp_height(pos))
        world[2] = 0.0
        return world_to_flex(world)

    def _done(self) -> None:
        if self.dump_visualizations:
            self.frames.append(self.render_image()[0])

    def pick_and_place_single(self, pick_pos: list | np.ndarray,
                              place_pos: list | np.ndarray) -> None:
        """One picker from `pick_pos` to `place_pos` (FleX coordinates)."""
        pick = self._at_grasp_height(pick_pos)
        self.scene.pick_and_place([(pick, self._place(place_pos))], self._params())
        self._done()

    def pick_and_place_dual(self, pick_pos_left: list | np.ndarray,
                            place_pos_left: list | np.ndarray,
                            pick_pos_right: list | np.ndarray,
                            place_pos_right: list | np.ndarray) -> None:
        """Both pickers at once (FleX coordinates)."""
        moves = [(self._at_grasp_height(pick_pos_left), self._place(place_pos_left)),
                 (self._at_grasp_height(pick_pos_right), self._place(place_pos_right))]
        self.scene.pick_and_place(moves, self._params())
        self._done()

    def movep(self, pos: list, speed: float | None = None, **kwargs: object) -> None:
        """Both pickers to `pos` holding `grasp_states`; a drop replays the hold as one
        pick-and-place (picker.py)."""
        action = np.concatenate([np.append(np.asarray(p, dtype=np.float64), float(g))
                                 for p, g in zip(pos, self.grasp_states, strict=True)])
        self.action_tool.step(action, self.scene)

    def pick_and_drop(self, pick_pos: list) -> None:
        raise NotImplementedError("pick_and_drop is not supported on the harness simulator "
                                  "(a drop from height needs free flight of a held cloth)")

    def pick_and_fling(self, pick_pos_left: list, pick_pos_right: list) -> None:
        raise NotImplementedError("pick_and_fling is not supported on the harness simulator "
                                  "(dynamic flinging is outside its quasi-static primitive)")

    # ------------------------------------------------------------- ground truth
    def get_square_keypoints_idx(self) -> list[int]:
        """The 3x3 keypoints of the grid, row*3+col, 0 = top-left (their formula on the
        simulated ClothSize)."""
        dimx, dimy = self.current_config["ClothSize"]
        cx, cy = int((dimx - 1) / 2), int((dimy - 1) / 2)
        rows, cols = (0, cy, dimy - 1), (0, cx, dimx - 1)
        return [r * dimx + c for r in rows for c in cols]

    def get_keypoints(self, keypoints_index: list[int] | np.ndarray) -> np.ndarray:
        """(K, 3) FleX positions of the given particles."""
        particles = self.scene.particle_pos().reshape(-1, 4)[:, :3].astype(np.float64)
        return particles[np.asarray(keypoints_index, dtype=np.int64)]

    def is_cloth_grasped(self) -> bool:
        return bool(self.scene.particle_pos().reshape(-1, 4)[:, 1].max() > 0.2)

    def close(self) -> None:
        self.scene.close()
