"""Acting with a Foldsformer network: one forward pass per observation on its frame stack
(the current depth and the observation's subgoal frames, baselines/foldsformer/inputs.py),
then BiFold's read-out (baselines/bifold/policy.py): argmax of the logits, the pick
snapped to the cloth mask, the place unconstrained, and the picture hook."""

from __future__ import annotations

import torch

from baselines.bifold.policy import BiFoldPolicy
from baselines.foldsformer.config import FoldsformerConfig
from baselines.foldsformer.inputs import frame_stack
from harness.types import Observation


def observation_inputs(observation: Observation, config: FoldsformerConfig
                       ) -> tuple[torch.Tensor, torch.Tensor]:
    """(frames (1, 1 + S, H, W), frames_valid (1, S)) as a training sample holds them."""
    frames, valid = frame_stack(observation.depth, list(observation.subgoals),
                                observation.camera.eye_height, config.height_scale_m,
                                config.subgoal_slots)
    return torch.from_numpy(frames)[None], torch.from_numpy(valid)[None]


class FoldsformerPolicy(BiFoldPolicy):
    """Acts on the (pick, place) logits of the current frame and the subgoals; the
    instruction is not read (Foldsformer is goal-conditioned)."""

    policy_name = "foldsformer"

    def logits(self, observation: Observation) -> torch.Tensor:
        """(2, H, W) logits (pick, place) for one observation."""
        frames, valid = observation_inputs(observation, self.model.config)
        device = self.device
        with torch.no_grad():
            logits = self.model(frames.to(device), valid.to(device))
        return logits[0].float().cpu()
