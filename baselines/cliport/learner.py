"""CLIPort's parts for the shared skeleton (baselines/common/learned.py): the network
(model.py), its loss (loss.py), its samples (data.py), and acting the way its agent's
`act(obs, info)` does: the pick is the attention's argmax, snapped to the cloth mask,
then the transport runs around that pick and the place is the argmax over its pixels x
rotations. CLIPort's agent reads the instruction from `info`; here it is
`Observation.instruction`, and the image goes through the same input function as the
training samples (baselines/cliport/inputs.py)."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from baselines.cliport.config import CLIPortConfig
from baselines.cliport.data import CLIPortSamples
from baselines.cliport.inputs import observation_batch
from baselines.cliport.loss import loss_function
from baselines.cliport.model import CLIPortModel
from baselines.cliport.official import official_names
from baselines.cliport.paper_model import PaperCLIPortModel
from baselines.common.heatmaps import argmax_pixels, pixel_softmax
from baselines.common.learner import Learner
from baselines.common.readout import Maps, masks_of
from harness.types import Action, Observation


def build_model(config: CLIPortConfig, context_frames: int, loading: bool) -> torch.nn.Module:
    if config.architecture == "official":
        # loading: the checkpoint (ours or the official one) holds every CLIP weight, so
        # vision_model's file is not read first
        return PaperCLIPortModel(config, clip_weights=not loading)
    return CLIPortModel(config)


def picture_maps(pick_logits: torch.Tensor, place_logits: torch.Tensor) -> Maps:
    """The pick softmax and the place softmax's maximum over rotations (over rotations
    and pixels), as trained."""
    return {"pick": pixel_softmax(pick_logits).numpy(),
            "place": pixel_softmax(place_logits).amax(0).numpy()}


def act(model: torch.nn.Module, config: CLIPortConfig, observations: Sequence[Observation]):
    inputs = observation_batch(observations)
    device = next(model.parameters()).device
    enc = model.encode(inputs["rgb"].to(device), inputs["height"].to(device),
                       [o.instruction for o in observations])
    pick_logits = model.pick_logits(enc).float().cpu()
    # "argmax": the official agent's pick, wherever it falls; "mask": snapped to the cloth
    picks = argmax_pixels(pick_logits, masks_of(observations)
                          if config.pick_readout == "mask" else None)
    place_logits = model.place_logits(enc, picks.to(device)).float().cpu()
    h, w = place_logits.shape[-2:]
    actions = []
    for pick, place in zip(picks, place_logits, strict=True):
        index = int(place.argmax())  # the first maximum, row-major over (A, H, W)
        row, col = (index // w) % h, index % w
        actions.append(Action.single(tuple(map(float, pick)), (col + 0.5, row + 0.5)))
    return actions, lambda: picture_maps(pick_logits[-1], place_logits[-1])


LEARNER = Learner(name="cliport", model=build_model, loss=loss_function, act=act,
                  samples=lambda base, config: CLIPortSamples(base, config),
                  official=official_names)
