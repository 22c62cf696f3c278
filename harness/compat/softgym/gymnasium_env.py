"""`ClothFoldEnv` registered with gymnasium (the optional `softgym` extra).

`gymnasium.make("harness.compat.softgym.gymnasium_env:SoftGymClothFold-v0",
cached_states=...)` imports this module and builds the env; gymnasium's API is
`reset(seed=...) -> (obs, info)` and `step -> (obs, reward, terminated, truncated, info)`,
so the SoftGym 4-tuple's `done` (the horizon) becomes `truncated`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from harness.compat.softgym.gym_env import ClothFoldEnv

ENV_ID = "SoftGymClothFold-v0"


class GymnasiumClothFold(gymnasium.Env):
    """gymnasium's Env around the SoftGym-style `ClothFoldEnv` (same keyword arguments)."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"]}

    def __init__(self, **kwargs: Any) -> None:
        self.env = ClothFoldEnv(**kwargs)
        box = self.env.action_space
        self.action_space = spaces.Box(box.low, box.high, dtype=np.float32)
        if self.env.observation_mode == "cam_rgb":
            self.observation_space = spaces.Box(
                0, 255, (self.env.camera_height, self.env.camera_width, 3), np.uint8)
        else:
            size = self.env.reset(0).size
            self.observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float64)
        self.render_mode = "rgb_array"

    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        config_id = (options or {}).get("config_id")
        if config_id is None:
            config_id = int(self.np_random.integers(len(self.env.cached_configs)))
        return self.env.reset(config_id), {"config_id": config_id}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, reward, done, info = self.env.step(action)
        return obs, float(reward), False, bool(done), info

    def render(self) -> np.ndarray:
        return self.env.get_image(self.env.camera_width, self.env.camera_height)

    def close(self) -> None:
        self.env.close()


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point=GymnasiumClothFold)
