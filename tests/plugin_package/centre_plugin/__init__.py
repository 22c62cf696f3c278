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


class MeanPlacePolicy(CentrePolicy):
    """Picks the mask centroid and places at a pixel learned from demonstrations."""

    def __init__(self, place_px: tuple[float, float]) -> None:
        self.place_px = place_px

    def act(self, observation: Observation) -> Action:
        return Action.single(super().act(observation).right.pick, self.place_px)

    def describe(self) -> dict:
        return {"policy": "mean_place", "config": {"place_px": list(self.place_px)}}


class MeanPlaceMethod(Method):
    """A learner in miniature: training reads the dataset, the checkpoint round-trips."""

    description = "test plugin: learns the mean demonstrated place pixel"
    needs_training = True

    def build(self, config: dict, seed: int) -> Policy:
        return MeanPlacePolicy(tuple(config.get("place_px", (112.0, 112.0))))

    def train(self, dataset, config: dict, seed: int) -> Policy:
        places = np.array([step.place_px for _, _, step in dataset.steps()])
        return MeanPlacePolicy(tuple(float(c) for c in places.mean(axis=0)))
