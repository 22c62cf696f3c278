"""A SoftGym-style cloth-folding environment (SoftGym's ClothFoldEnv API) on our physics.

`reset(config_id=None) -> obs`, `step(action) -> (obs, reward, done, info)` with the
`PickerPickPlace` action space (per picker `[x, y, z, pick]`, FleX frame, picker.py),
`get_image(width, height)`, `get_state()` / `set_state()` (`particle_pos` as pyflex lays it
out), `get_current_config()`, `get_camera_params()` and `cached_configs` /
`cached_init_states` from a SoftGym `(configs, states)` pickle (cached_states.py).
`normalize(env)` rescales actions from [-1, 1] to the action space, as SoftGym's
`normalize` wrapper does.

Reward and info follow SoftGym's ClothFold: the cloth's left half of columns should lie
on its mirrored right half, which stays put (reward = -(mean distance between the halves
+ 1.2 x mean displacement of the right half)); `normalized_performance` is 0 at the start
and 1 for a perfect fold. The episode ends after `horizon` actions.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from harness.compat.softgym.cached_states import SoftGymStart, load_cached_states
from harness.compat.softgym.conversions import softgym_camera_params
from harness.compat.softgym.picker import Box, PickerPickPlace
from harness.compat.softgym.scene import Scene

OBSERVATION_MODES = ("cam_rgb", "key_point", "point_cloud")
MAX_PARTICLES = 120 * 120  # SoftGym pads point clouds to this many particles


class ClothFoldEnv:
    """SoftGym's ClothFold with `action_mode="pickerpickplace"` on the harness simulator."""

    def __init__(self, cached_states: str | Path | Sequence[SoftGymStart],
                 observation_mode: str = "cam_rgb", num_picker: int = 2, horizon: int = 100,
                 camera_width: int = 224, camera_height: int = 224,
                 sim_preset: str = "default", seed: int = 0) -> None:
        if observation_mode not in OBSERVATION_MODES:
            raise ValueError(f"unknown observation_mode {observation_mode!r}; valid: "
                             + ", ".join(OBSERVATION_MODES))
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        starts = (load_cached_states(cached_states) if isinstance(cached_states, (str, Path))
                  else list(cached_states))
        if not starts:
            raise ValueError("no cached states given; valid: a (configs, states) pickle or a "
                             "non-empty list of SoftGymStart")
        self.cached_configs = [s.config for s in starts]
        self.cached_init_states = [s.state for s in starts]
        self.observation_mode = observation_mode
        self.horizon = horizon
        self.camera_width, self.camera_height = camera_width, camera_height
        self.scene = Scene(sim_preset, camera_height)
        self.action_tool = PickerPickPlace(num_picker=num_picker, picker_low=(-0.5, 0.0, -0.5),
                                           picker_high=(0.5, 0.3, 0.5))
        self.action_space: Box = self.action_tool.action_space
        self._rng = np.random.default_rng(seed)
        self.current_config_id: int | None = None
        self.time_step = 0
        self._init_pos = np.zeros((0, 3))
        self._groups = (np.zeros(0, int), np.zeros(0, int))
        self._performance_init = 0.0

    # ----------------------------------------------------------------- gym API
    def reset(self, config_id: int | None = None) -> np.ndarray:
        n = len(self.cached_configs)
        if config_id is None:
            config_id = int(self._rng.integers(n))
        if not 0 <= config_id < n:
            raise ValueError(f"config_id {config_id!r} out of range; valid: 0..{n - 1}")
        self.current_config_id = config_id
        self.scene.load(SoftGymStart(self.cached_configs[config_id],
                                     self.cached_init_states[config_id]))
        x = self._positions()
        keypoints = self.scene.grid_keypoints()
        centre = x[[keypoints[0], keypoints[8]]].mean(axis=0)
        self.action_tool.reset([centre[0], 0.1, centre[2]])
        ny, nx = self.scene.mesh.metadata["grid_shape"]
        grid = np.arange(nx * ny).reshape(ny, nx)
        half = nx // 2
        self._groups = (grid[:, :half].ravel(), np.flip(grid, axis=1)[:, :half].ravel())
        self._init_pos = x
        self.time_step = 0
        self._performance_init = self._performance()[0]
        return self._get_obs()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, dict[str, float]]:
        if self.current_config_id is None:
            raise RuntimeError("call reset() before step()")
        self.action_tool.step(np.asarray(action, dtype=np.float64), self.scene)
        self.time_step += 1
        performance, group, fixation = self._performance()
        span = 0.0 - self._performance_init
        info = {"performance": performance,
                "normalized_performance": (performance - self._performance_init) / span
                if span else 0.0,
                "neg_group_dist": -group, "neg_fixation_dist": -fixation}
        return self._get_obs(), performance, self.time_step >= self.horizon, info

    def close(self) -> None:
        self.scene.close()

    # -------------------------------------------------------------- softgym API
    def get_image(self, width: int = 720, height: int = 720) -> np.ndarray:
        """(height, width, 3) uint8 RGB from the scene's camera."""
        return self.scene.render(width, height).rgb.copy()

    def get_state(self) -> dict[str, Any]:
        n = self.action_tool.num_picker
        shapes = np.zeros((n, 14), np.float32)
        shapes[:, :3] = shapes[:, 3:6] = self.action_tool.positions
        shapes[:, 6] = shapes[:, 10] = 1.0
        return {"particle_pos": self.scene.particle_pos(),
                "particle_vel": self.scene.velocities(), "shape_pos": shapes.ravel(),
                "phase": np.zeros(self.scene.mesh.num_vertices, np.int32),
                "camera_params": self.scene.camera_params}

    def set_state(self, state: dict[str, Any]) -> None:
        self.scene.set_particle_pos(state["particle_pos"])
        if "shape_pos" in state and len(state["shape_pos"]):
            shapes = np.asarray(state["shape_pos"]).reshape(-1, 14)
            self.action_tool.positions = shapes[:self.action_tool.num_picker, :3].astype(float)

    def get_current_config(self) -> dict[str, Any]:
        return dict(self.scene.config)

    def get_camera_params(self) -> tuple[np.ndarray, np.ndarray]:
        """(cam_pos, cam_angle), as SoftGym's ClothEnv returns them."""
        params = softgym_camera_params(self.scene.camera)["default_camera"]
        return params["pos"], params["angle"]

    @property
    def camera_params(self) -> dict[str, Any]:
        return self.scene.camera_params

    # ---------------------------------------------------------------- internals
    def _positions(self) -> np.ndarray:
        return self.scene.flex_positions()

    def _performance(self) -> tuple[float, float, float]:
        x = self._positions()
        a, b = self._groups
        group = float(np.linalg.norm(x[a] - x[b], axis=1).mean())
        fixation = float(np.linalg.norm(x[b] - self._init_pos[b], axis=1).mean())
        return -group - 1.2 * fixation, group, fixation

    def _get_obs(self) -> np.ndarray:
        if self.observation_mode == "cam_rgb":
            return self.get_image(self.camera_width, self.camera_height)
        x = self._positions()
        if self.observation_mode == "key_point":
            k = self.scene.grid_keypoints()
            corners = x[[k[0], k[6], k[2], k[8]]]  # SoftGym's order: p1, p2, p3, p4
            return np.concatenate([corners.ravel(), self.action_tool.positions.ravel()])
        cloud = np.zeros(3 * MAX_PARTICLES)
        cloud[:x.size] = x.ravel()
        return np.concatenate([cloud, self.action_tool.positions.ravel()])


class NormalizedEnv:
    """SoftGym's `normalize` wrapper: actions in [-1, 1] rescaled to the action space."""

    def __init__(self, env: ClothFoldEnv) -> None:
        self._wrapped_env = env

    @property
    def action_space(self) -> Box:
        ones = np.ones(self._wrapped_env.action_space.shape, np.float32)
        return Box(-ones, ones)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, dict[str, float]]:
        space = self._wrapped_env.action_space
        if np.shape(action) != space.shape:
            raise ValueError(f"action has shape {np.shape(action)}; valid: {space.shape[0]} "
                             "values in [-1, 1] ([x, y, z, pick] per picker)")
        scaled = space.low + (np.asarray(action) + 1.0) * 0.5 * (space.high - space.low)
        return self._wrapped_env.step(np.clip(scaled, space.low, space.high))

    def __getattr__(self, name: str) -> Any:
        if name == "_wrapped_env":
            raise AttributeError(name)
        return getattr(self._wrapped_env, name)


normalize = NormalizedEnv
