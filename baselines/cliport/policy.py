"""Acting with a CLIPort network, the way its agent's `act(obs, info)` does: the pick is the
attention's argmax (snapped to the cloth mask, baselines/common/heatmaps.py
`argmax_pixels`), then the transport runs around that pick and the place is the argmax
over its pixels x rotations. CLIPort's agent reads the instruction from `info`; here it
is `Observation.instruction`, and the image goes through the same input function as the
training samples (baselines/cliport/inputs.py).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch

from baselines.cliport.inputs import observation_batch
from baselines.common.heatmaps import argmax_pixels, pixel_softmax
from baselines.common.policy import NetworkPolicy
from harness.types import Action, Observation


class Decision(NamedTuple):
    """One observation's outputs: the pick, the place, the transport's rotation bin and
    both logit maps."""

    pick: tuple[float, float]
    place: tuple[float, float]
    rotation: int
    pick_logits: torch.Tensor  # (H, W)
    place_logits: torch.Tensor  # (A, H, W)


class CLIPortPolicy(NetworkPolicy):
    """Pick by attention, place by transport around that pick."""

    policy_name = "cliport"
    _last: Decision | None = None

    def decide(self, observation: Observation) -> Decision:
        inputs = observation_batch(observation)
        device = self.device
        model = self.model
        with torch.no_grad():
            enc = model.encode(inputs["rgb"].to(device), inputs["height"].to(device),
                               [observation.instruction])
            pick_logits = model.pick_logits(enc).float().cpu()
            mask = torch.from_numpy(np.asarray(observation.mask, bool))[None]
            pick = argmax_pixels(pick_logits, mask)
            place_logits = model.place_logits(enc, pick.to(device))[0].float().cpu()
        h, w = place_logits.shape[-2:]
        index = int(place_logits.argmax())  # the first maximum, row-major over (A, H, W)
        rotation, row, col = index // (h * w), (index // w) % h, index % w
        return Decision(tuple(map(float, pick[0])), (col + 0.5, row + 0.5), rotation,
                        pick_logits[0], place_logits)

    def act(self, observation: Observation) -> Action:
        decision = self.decide(observation)
        self._last = decision
        return Action.single(decision.pick, decision.place)

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        # one forward pass per observation: actions must not depend on the batching
        return [self.act(o) for o in observations]

    def last_heatmaps(self) -> dict[str, Any] | None:
        """The pick softmax and the place softmax's maximum over rotations, of the last
        observation acted on (harness/methods/base.py's picture hook)."""
        if self._last is None:
            return None
        pick = pixel_softmax(self._last.pick_logits)
        place = pixel_softmax(self._last.place_logits).amax(0)  # over rotations and pixels
        return {"pick": pick.numpy(), "place": place.numpy()}
