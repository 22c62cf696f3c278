"""Foldsformer's parts for the shared skeleton (baselines/common/learned.py): the network
(model.py), its loss (loss.py), its samples (data.py), and acting: one forward pass on
the frame stacks (the current depth and the observation's subgoal frames, inputs.py),
then the shared read-out (baselines/common/readout.py). The instruction is not read
(Foldsformer is goal-conditioned). Weights saved by the official train.py are renamed by
official.py."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from baselines.common.learner import Learner
from baselines.common.readout import heatmap_actions, sigmoid_maps
from baselines.foldsformer.config import FoldsformerConfig
from baselines.foldsformer.data import FoldsformerSamples
from baselines.foldsformer.inputs import config_observation_frames
from baselines.foldsformer.loss import loss_function
from baselines.foldsformer.model import FoldsformerModel
from baselines.foldsformer.official import official_names
from harness.types import Observation


def build_model(config: FoldsformerConfig, context_frames: int,
                loading: bool) -> FoldsformerModel:
    return FoldsformerModel(config)


def act(model: FoldsformerModel, config: FoldsformerConfig,
        observations: Sequence[Observation]):
    frames, valid = config_observation_frames(observations, config)
    device = next(model.parameters()).device
    logits = model(torch.from_numpy(frames).to(device),
                   torch.from_numpy(valid).to(device)).float().cpu()
    return heatmap_actions(logits, observations), lambda: sigmoid_maps(logits[-1])


LEARNER = Learner(name="foldsformer", model=build_model, loss=loss_function, act=act,
                  samples=FoldsformerSamples, reads_rgb=False,
                  official=official_names)
