"""The scripted expert of Deng et al., reached through the same interface as learners.

pick = keypoint[pick]; place = pick + gamma * (keypoint[place] - pick), with keypoints
re-read from the simulator at every step. It reads `Observation.privileged`, which the
harness fills only for privileged methods (and for oracle-performed steps).

A bimanual step (`tasks.plan.BimanualStepPlan`) applies the same rule to each acting arm's
`ArmPlan` and returns a two-arm (or one-arm) action: the simulator moves both grippers
together (harness/sim/pybullet_backend.py `pick_and_place`). A unimanual step takes the
path it always took, with the right arm (`Action.single`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.methods.base import Method, Policy, check_config_keys
from harness.types import Action, Observation, PixelPickPlace


def oracle_world_targets(observation: Observation) -> tuple[np.ndarray, np.ndarray]:
    """World pick and place points of the oracle for this step."""
    if observation.privileged is None:
        raise RuntimeError("the oracle needs privileged keypoints; the harness gave none")
    step = observation.privileged.step
    keypoints = observation.privileged.keypoints_world
    pick = keypoints[step.pick_keypoint]
    place = pick + step.gamma * (keypoints[step.place_keypoint] - pick)
    return pick, place


def oracle_arm_targets(observation: Observation) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World pick and place points per acting arm of a bimanual step, in ARMS order."""
    if observation.privileged is None:
        raise RuntimeError("the oracle needs privileged keypoints; the harness gave none")
    keypoints = observation.privileged.keypoints_world
    out = {}
    for name, arm in observation.privileged.step.arms.items():  # type: ignore[union-attr]
        pick = keypoints[arm.pick_keypoint]
        out[name] = pick, pick + arm.gamma * (keypoints[arm.place_keypoint] - pick)
    return out


class OraclePolicy(Policy):
    """The expert; `pick_offset_m` > 0 displaces its pick (and with it the place) in a
    seeded random horizontal direction, a controlled imperfection for metric checks."""

    def __init__(self, pick_offset_m: float = 0.0, seed: int = 0) -> None:
        self.pick_offset_m = float(pick_offset_m)
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def act(self, observation: Observation) -> Action:
        if observation.privileged is not None and isinstance(
                getattr(observation.privileged.step, "arms", None), dict):
            return self._act_bimanual(observation)
        pick, place = oracle_world_targets(observation)
        if self.pick_offset_m > 0.0:
            angle = self.rng.uniform(0.0, 2.0 * np.pi)
            offset = self.pick_offset_m * np.array([np.cos(angle), np.sin(angle), 0.0])
            pick, place = pick + offset, place + offset
        camera = observation.camera
        return Action.single(camera.world_to_pixel(pick), camera.world_to_pixel(place))

    def _act_bimanual(self, observation: Observation) -> Action:
        camera = observation.camera
        arms = {}
        for name, (pick, place) in oracle_arm_targets(observation).items():
            if self.pick_offset_m > 0.0:
                angle = self.rng.uniform(0.0, 2.0 * np.pi)
                offset = self.pick_offset_m * np.array([np.cos(angle), np.sin(angle), 0.0])
                pick, place = pick + offset, place + offset
            arms[name] = PixelPickPlace(tuple(map(float, camera.world_to_pixel(pick))),
                                        tuple(map(float, camera.world_to_pixel(place))))
        return Action(**arms)

    def describe(self) -> dict[str, Any]:
        return {"policy": "oracle", "config": {"pick_offset_m": self.pick_offset_m}}


@dataclass(frozen=True)
class OracleConfig:
    pick_offset_m: float = 0.0  # > 0: pick (and place) displaced in a seeded direction


class Oracle(Method):
    name = "oracle"  # its key in harness/methods/registry.py BUILTIN_METHODS
    description = "scripted expert (privileged keypoints); config pick_offset_m displaces it"
    privileged = True
    config_class = OracleConfig

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        check_config_keys("oracle", config, ("pick_offset_m",))
        return OraclePolicy(config.get("pick_offset_m", 0.0), seed)
