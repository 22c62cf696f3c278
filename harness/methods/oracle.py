"""The scripted expert of Deng et al., reached through the same interface as learners.

pick = keypoint[pick]; place = pick + gamma * (keypoint[place] - pick), with keypoints
re-read from the simulator at every step. It reads `Observation.privileged`, which the
harness fills only for privileged methods (and for oracle-performed steps).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harness.methods.base import Method, Policy
from harness.methods.registry import register_method
from harness.types import Action, Observation


def oracle_world_targets(observation: Observation) -> tuple[np.ndarray, np.ndarray]:
    """World pick and place points of the oracle for this step."""
    if observation.privileged is None:
        raise RuntimeError("the oracle needs privileged keypoints; the harness gave none")
    step = observation.privileged.step
    keypoints = observation.privileged.keypoints_world
    pick = keypoints[step.pick_keypoint]
    place = pick + step.gamma * (keypoints[step.place_keypoint] - pick)
    return pick, place


class OraclePolicy(Policy):
    def act(self, observation: Observation) -> Action:
        pick, place = oracle_world_targets(observation)
        camera = observation.camera
        return Action.single(camera.world_to_pixel(pick), camera.world_to_pixel(place))


@register_method("oracle")
class Oracle(Method):
    description = "scripted expert (privileged keypoints)"
    privileged = True

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        return OraclePolicy()
