"""A SoftGym-style cloth-folding environment (SoftGym's ClothFoldEnv API) on our physics.

`reset(config_id=None) -> obs`, `step(action, record_continuous_video=False,
img_size=None) -> (obs, reward, done, info)` with the `PickerPickPlace` action space (per
picker `[x, y, z, pick]`, FleX frame, picker.py) or, with `action_mode="picker"`,
SoftGym's relative `Picker` moves; `action_space.sample()` and `observation_space`;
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
from harness.compat.softgym.env_args import check_action_mode, check_softgym_kwargs
from harness.compat.softgym.picker import Box, PickerPickPlace
from harness.compat.softgym.scene import Scene

OBSERVATION_MODES = ("cam_rgb", "key_point", "point_cloud")
MAX_PARTICLES = 120 * 120  # SoftGym pads point clouds to this many particles


class ClothFoldEnv:
    """SoftGym's ClothFold with a picker action mode on the harness simulator.

    Takes SoftGym's constructor keywords (env_args.py: honoured, ignored with a warning,
    or refused in one line); `cached_states` may be given as SoftGym's
    `cached_states_path`. `num_variations` keeps the first that many cached states (SoftGym
    would generate more; the harness cannot).
    """

    def __init__(self, cached_states: str | Path | Sequence[SoftGymStart] | None = None,
                 observation_mode: str = "cam_rgb", action_mode: str = "pickerpickplace",
                 num_picker: int = 2, horizon: int = 100, camera_width: int = 224,
                 camera_height: int = 224, num_variations: int | None = None,
                 action_repeat: int | None = None, sim_preset: str = "default",
                 seed: int = 0, **softgym_kwargs: Any) -> None:
        path = check_softgym_kwargs(softgym_kwargs)
        if (cached_states is None) == (path is None):
            raise ValueError("give the cached states once: cached_states or SoftGym's "
                             "cached_states_path (a (configs, states) pickle)")
        cached_states = cached_states if path is None else path
        self.action_mode = check_action_mode(action_mode)
        if observation_mode not in OBSERVATION_MODES:
            raise ValueError(f"unknown observation_mode {observation_mode!r}; valid: "
                             + ", ".join(OBSERVATION_MODES))
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        # FlexEnv's default repeats an action 8 times; one absolute target needs one
        self.action_repeat = (action_repeat if action_repeat is not None
                              else 8 if action_mode == "picker" else 1)
        if self.action_repeat < 1:
            raise ValueError(f"action_repeat must be >= 1, got {self.action_repeat}")
        starts = (load_cached_states(cached_states) if isinstance(cached_states, (str, Path))
                  else list(cached_states))
        if not starts:
            raise ValueError("no cached states given; valid: a (configs, states) pickle or a "
                             "non-empty list of SoftGymStart")
        if num_variations is not None:
            if not 1 <= num_variations <= len(starts):
                raise ValueError(f"num_variations {num_variations!r} is not available; valid: "
                                 f"1..{len(starts)} (the cached states given)")
            starts = starts[:num_variations]
        self.num_variations = len(starts)
        self.cached_configs = [s.config for s in starts]
        self.cached_init_states = [s.state for s in starts]
        self.observation_mode = observation_mode
        self.horizon = horizon
        self.camera_width, self.camera_height = camera_width, camera_height
        self.scene = Scene(sim_preset, camera_height)
        self.action_tool = PickerPickPlace(num_picker=num_picker, picker_low=(-0.5, 0.0, -0.5),
                                           picker_high=(0.5, 0.3, 0.5),
                                           relative=action_mode == "picker")
        self.action_space: Box = self.action_tool.action_space
        self.action_space.seed(seed)
        self.observation_space = Box(*_unbounded(self._observation_shape()))
        self._rng = np.random.default_rng(seed)
        self.current_config_id: int | None = None
        self.time_step = 0
        self._init_pos = np.zeros((0, 3))
        self._groups = (np.zeros(0, int), np.zeros(0, int))
        self._performance_init = 0.0

    def _observation_shape(self) -> tuple[int, ...]:
        """SoftGym ClothEnv's: the image, or 4 corners / all particles (padded) and the
        pickers, flat."""
        pickers = 3 * self.action_tool.num_picker
        if self.observation_mode == "cam_rgb":
            return (self.camera_height, self.camera_width, 3)
        if self.observation_mode == "key_point":
            return (12 + pickers,)
        return (3 * MAX_PARTICLES + pickers,)

    # ----------------------------------------------------------------- gym API
    def reset(self, config_id: int | None = None, *, config: dict | None = None,
              initial_state: dict | None = None) -> np.ndarray:
        """A cached start (`config_id`, drawn if None), or SoftGym's `config` and
        `initial_state` given directly."""
        n = len(self.cached_configs)
        if config is not None or initial_state is not None:
            if config is None or initial_state is None:
                raise ValueError("reset(config=..., initial_state=...) needs both")
            start = SoftGymStart(config, initial_state)
        else:
            if config_id is None:
                config_id = int(self._rng.integers(n))
            if not 0 <= config_id < n:
                raise ValueError(f"config_id {config_id!r} out of range; valid: 0..{n - 1}")
            start = SoftGymStart(self.cached_configs[config_id],
                                 self.cached_init_states[config_id])
        self.current_config_id = config_id
        self.scene.load(start)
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

    def step(self, action: np.ndarray, record_continuous_video: bool = False,
             img_size: int | None = None) -> tuple[np.ndarray, float, bool, dict[str, Any]]:
        """SoftGym's FlexEnv.step: the action `action_repeat` times; with
        `record_continuous_video`, a frame of `img_size` every other repeat in
        `info["flex_env_recorded_frames"]`."""
        if not self._init_pos.size:
            raise RuntimeError("call reset() before step()")
        frames = []
        for i in range(self.action_repeat):
            self.action_tool.step(np.asarray(action, dtype=np.float64), self.scene)
            if record_continuous_video and i % 2 == 0:
                size = self.camera_width if img_size is None else int(img_size)
                frames.append(self.get_image(size, size))
        self.time_step += 1
        performance, group, fixation = self._performance()
        span = 0.0 - self._performance_init
        info = {"performance": performance,
                "normalized_performance": (performance - self._performance_init) / span
                if span else 0.0,
                "neg_group_dist": -group, "neg_fixation_dist": -fixation}
        if record_continuous_video:
            info["flex_env_recorded_frames"] = frames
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


def _unbounded(shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """SoftGym's observation bounds: -inf..inf, float32."""
    return np.full(shape, -np.inf, np.float32), np.full(shape, np.inf, np.float32)


class NormalizedEnv:
    """SoftGym's `normalize` wrapper: actions in [-1, 1] rescaled to the action space."""

    def __init__(self, env: ClothFoldEnv) -> None:
        self._wrapped_env = env
        ones = np.ones(env.action_space.shape, np.float32)
        self._action_space = Box(-ones, ones)

    @property
    def action_space(self) -> Box:
        return self._action_space

    def step(self, action: np.ndarray, **kwargs: Any
             ) -> tuple[np.ndarray, float, bool, dict[str, Any]]:
        """The wrapped env's step (its keywords too) on the rescaled action."""
        space = self._wrapped_env.action_space
        if np.shape(action) != space.shape:
            raise ValueError(f"action has shape {np.shape(action)}; valid: {space.shape[0]} "
                             "values in [-1, 1] ([x, y, z, pick] per picker)")
        scaled = space.low + (np.asarray(action) + 1.0) * 0.5 * (space.high - space.low)
        return self._wrapped_env.step(np.clip(scaled, space.low, space.high), **kwargs)

    def __getattr__(self, name: str) -> Any:
        if name == "_wrapped_env":
            raise AttributeError(name)
        return getattr(self._wrapped_env, name)


normalize = NormalizedEnv
