"""A uniform random policy: the floor every learned method must clear."""

from __future__ import annotations

from typing import Any

import numpy as np

from harness.methods.base import Method, Policy, check_config_keys
from harness.methods.registry import register_method
from harness.types import Action, Observation


class RandomPolicy(Policy):
    """Pick uniformly among cloth-mask pixels, place uniformly in the image."""

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def act(self, observation: Observation) -> Action:
        rows, cols = np.nonzero(observation.mask)
        h, w = observation.mask.shape
        if len(rows) == 0:
            pick = (self.rng.uniform(0, w), self.rng.uniform(0, h))
        else:
            i = int(self.rng.integers(len(rows)))
            pick = (cols[i] + 0.5, rows[i] + 0.5)
        place = (self.rng.uniform(0, w), self.rng.uniform(0, h))
        return Action.single(pick, place)


@register_method("random")
class Random(Method):
    description = "uniform pick on the cloth mask, uniform place"

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        check_config_keys("random", config, ())
        return RandomPolicy(seed)
