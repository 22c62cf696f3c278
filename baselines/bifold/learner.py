"""BiFold's parts for the shared skeleton (baselines/common/learned.py): the network
(model.py), its loss (loss.py), the shared samples as they are, and acting: one forward
pass, then the shared read-out (baselines/common/readout.py)."""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import torch

from baselines.bifold.config import BiFoldConfig
from baselines.bifold.data import samples
from baselines.bifold.inputs import observation_inputs
from baselines.bifold.loss import loss_function
from baselines.bifold.model import BiFoldModel
from baselines.bifold.official import official_names
from baselines.common.learner import Learner
from baselines.common.readout import heatmap_actions, sigmoid_maps
from harness.types import Observation


def build_model(config: BiFoldConfig, context_frames: int, loading: bool) -> BiFoldModel:
    if not loading:
        return BiFoldModel(config, context_frames)
    with warnings.catch_warnings():
        # the towers' weights come from the checkpoint next, so random base weights under
        # LoRA (towers.py warns of them) are overwritten, not trained
        warnings.filterwarnings("ignore", message="LoRA on a randomly initialised tower")
        return BiFoldModel(config, context_frames)


def act(model: BiFoldModel, config: BiFoldConfig, observations: Sequence[Observation]):
    rgb, ctx, valid = observation_inputs(observations, model.context_frames, config)
    device = next(model.parameters()).device
    logits = model(rgb.to(device), [o.instruction for o in observations], ctx.to(device),
                   valid.to(device)).float().cpu()
    # the official read-out takes the argmax of the sigmoid maps (bifold/models/utils.py
    # `sample_from_heatmap`), where saturated pixels tie at 1.0
    maps = torch.sigmoid(logits) if config.readout == "sigmoid" else logits
    return heatmap_actions(maps, observations), lambda: sigmoid_maps(logits[-1])


LEARNER = Learner(name="bifold", model=build_model, loss=loss_function, act=act,
                  samples=samples, official=official_names)
