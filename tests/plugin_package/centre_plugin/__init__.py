"""A third-party method living outside the harness: pick the mask centroid, place it at the
image centre. It is found only through its `harness.methods` entry point."""

from __future__ import annotations

import time
from dataclasses import dataclass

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


class BatchedCentrePolicy(CentrePolicy):
    """CentrePolicy acting on every waiting episode in one call, plus a seeded jitter drawn
    from (episode seed, step), so its actions cannot depend on the batching."""

    def __init__(self) -> None:
        self.batch_sizes: list[int] = []

    def act(self, observation: Observation) -> Action:
        good = super().act(observation)
        rng = np.random.default_rng([observation.episode_seed, observation.step_index])
        du, dv = rng.uniform(-2.0, 2.0, size=2)
        return Action.single((good.right.pick[0] + du, good.right.pick[1] + dv),
                             good.right.place)

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        self.batch_sizes.append(len(observations))
        return [self.act(o) for o in observations]


class BatchedCentreMethod(Method):
    description = "test plugin: CentrePolicy, loaded once, acting batched"
    batched = True
    context_frames = 0

    def build(self, config: dict, seed: int) -> Policy:
        return BatchedCentrePolicy()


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


class MisbehavingPolicy(CentrePolicy):
    """Acts like CentrePolicy, except that its k-th call in an episode does `modes[k]`
    (cycling): return an action the protocol must refuse, or raise."""

    def __init__(self, modes: list[str], seed: int) -> None:
        self.modes = modes
        self.seed = seed
        self.calls = seed  # episode seed e starts at modes[e]: one run covers every mode

    def reset(self) -> None:
        self.calls = self.seed

    def act(self, observation: Observation):
        mode = self.modes[self.calls % len(self.modes)]
        self.calls += 1
        good = super().act(observation)
        h = observation.mask.shape[0]
        if mode == "ok":
            return good
        if mode == "slow":  # keeps a run alive while a test starts a second one
            time.sleep(60)
            return good
        if mode == "second_arm":
            return Action(left=good.right, right=good.right)
        if mode == "off_image":
            return Action.single((-5.0, h / 2), good.right.place)
        if mode == "non_finite":
            return Action.single(good.right.pick, (float("nan"), float("inf")))
        if mode == "not_an_action":
            return {"pick": good.right.pick, "place": good.right.place}
        if mode == "raise_runtime":
            raise RuntimeError("the model ran out of ideas")
        if mode == "raise_value":
            raise ValueError("bad tensor shape (3, 224)")
        raise AssertionError(f"unknown mode {mode}")


@dataclass(frozen=True)
class MisbehavingConfig:
    """The plugin's one option: what each call in an episode does, cycling."""

    modes: tuple[str, ...] = ("ok",)


class MisbehavingMethod(Method):
    description = "test plugin: refused actions and exceptions on purpose"
    config_class = MisbehavingConfig  # declared, so a misspelt key is refused

    def build(self, config: dict, seed: int) -> Policy:
        return MisbehavingPolicy(list(config.get("modes", ["ok"])), seed)
