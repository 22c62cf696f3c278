"""A third-party method living outside the harness: pick the mask centroid, place it at the
image centre. It is found only through its `harness.methods` entry point."""

from __future__ import annotations

import numpy as np

from harness.methods.base import Method, Policy
from harness.types import Action, Observation


class CentrePolicy(Policy):
    def act(self, observation: Observation) -> Action:
        rows, cols = np.nonzero(observation.mask)
        h, w = observation.mask.shape
        pick = (float(cols.mean()) + 0.5, float(rows.mean()) + 0.5) if len(rows) else (w / 2, h / 2)
        return Action.single(pick, (w / 2, h / 2))


class CentreMethod(Method):
    description = "test plugin: mask centroid to image centre"

    def build(self, config: dict, seed: int) -> Policy:
        return CentrePolicy()
