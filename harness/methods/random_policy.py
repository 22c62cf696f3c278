"""A uniform random policy: the floor every learned method must clear."""

from __future__ import annotations

from typing import Any

import numpy as np

from harness.methods.base import Method, Policy, check_config_keys
from harness.methods.config import NoConfig
from harness.types import Action, Observation


class SeededPolicy(Policy):
    """A per-episode policy with its own random stream, restarted at every episode."""

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def mask_pixel(self, mask: np.ndarray) -> tuple[float, float] | None:
        """The centre of a uniformly drawn cloth pixel, or None when no cloth is in view."""
        rows, cols = np.nonzero(mask)
        if len(rows) == 0:
            return None
        i = int(self.rng.integers(len(rows)))
        return (cols[i] + 0.5, rows[i] + 0.5)


class RandomPolicy(SeededPolicy):
    """Pick uniformly among cloth-mask pixels, place uniformly in the image."""

    def act(self, observation: Observation) -> Action:
        h, w = observation.mask.shape
        pick = self.mask_pixel(observation.mask)
        if pick is None:
            pick = (self.rng.uniform(0, w), self.rng.uniform(0, h))
        place = (self.rng.uniform(0, w), self.rng.uniform(0, h))
        return Action.single(pick, place)


class Random(Method):
    name = "random"  # its key in harness/methods/registry.py BUILTIN_METHODS
    description = "uniform pick on the cloth mask, uniform place"
    config_class = NoConfig

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        check_config_keys("random", config, ())
        return RandomPolicy(seed)
