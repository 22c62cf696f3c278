"""BiFold's parts for the shared skeleton (baselines/common/learned.py): the network
(model.py), its loss (loss.py), the shared samples as they are, and acting: one forward
pass, then the shared read-out (baselines/common/readout.py); with arms "both" each arm's
pick and place, and the arms that act chosen as baselines/common/arms.py says."""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import torch

from baselines.bifold.config import BiFoldConfig, two_arm_config
from baselines.bifold.data import samples
from baselines.bifold.inputs import observation_inputs
from baselines.bifold.loss import loss_function
from baselines.bifold.model import BiFoldModel
from baselines.bifold.official import official_names
from baselines.common.arms import acting_rows, picture_arm, two_arm_actions
from baselines.common.heatmaps import argmax_pixels
from baselines.common.image_metrics import ArmPrediction, HeadMap, Prediction
from baselines.common.learner import Learner
from baselines.common.readout import LEFT, RIGHT, heatmap_actions, masks_of, sigmoid_maps
from harness.types import Observation


def build_model(config: BiFoldConfig, context_frames: int, loading: bool) -> BiFoldModel:
    if not loading:
        return BiFoldModel(config, context_frames)
    with warnings.catch_warnings():
        # the towers' weights come from the checkpoint next, so random base weights under
        # LoRA (towers.py warns of them) are overwritten, not trained
        warnings.filterwarnings("ignore", message="LoRA on a randomly initialised tower")
        return BiFoldModel(config, context_frames)


def forward(model: BiFoldModel, config: BiFoldConfig, observations: Sequence[Observation]
            ) -> tuple[torch.Tensor, torch.Tensor]:
    """(logits, maps read out) of one forward pass, (B, 2 or 4, H, W) on the CPU."""
    rgb, ctx, valid = observation_inputs(observations, model.context_frames, config)
    device = next(model.parameters()).device
    logits = model(rgb.to(device), [o.instruction for o in observations], ctx.to(device),
                   valid.to(device)).float().cpu()
    # the official read-out takes the argmax of the sigmoid maps (bifold/models/utils.py
    # `sample_from_heatmap`), where saturated pixels tie at 1.0
    return logits, torch.sigmoid(logits) if config.readout == "sigmoid" else logits


def act(model: BiFoldModel, config: BiFoldConfig, observations: Sequence[Observation]):
    logits, maps = forward(model, config, observations)
    if config.arms == "both":
        return two_arm_act(logits, maps, config, observations)
    return heatmap_actions(maps, observations), lambda: sigmoid_maps(logits[-1])


def two_arm_readout(logits: torch.Tensor, maps: torch.Tensor, config: BiFoldConfig,
                    observations: Sequence[Observation]
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(picks, places) (B, 2, 2) per arm and (B, 2) acting arms from (B, 4, H, W) maps:
    each arm's pick (snapped to the mask) and place, the acting arms by `idle_maps` (the
    official confidence: the sigmoid of the pick map at the chosen pick pixel)."""
    masks = masks_of(observations)
    b = len(observations)
    picks = torch.stack([argmax_pixels(maps[:, 2 * arm], masks) for arm in (0, 1)], 1)
    places = torch.stack([argmax_pixels(maps[:, 2 * arm + 1]) for arm in (0, 1)], 1)
    cols, rows = picks[..., 0].long(), picks[..., 1].long()  # pixel centres -> indices
    probs = torch.sigmoid(logits)
    confidence = torch.stack([probs[torch.arange(b), 2 * arm, rows[:, arm], cols[:, arm]]
                              for arm in (0, 1)], 1)
    acting = acting_rows(config.idle_maps, confidence, config.arm_threshold,
                         [o.instruction for o in observations])
    return picks, places, acting


def two_arm_act(logits: torch.Tensor, maps: torch.Tensor, config: BiFoldConfig,
                observations: Sequence[Observation]):
    """Actions from (B, 4, H, W) maps (`two_arm_readout`); the picture hook shows an
    acting arm's two maps."""
    picks, places, acting = two_arm_readout(logits, maps, config, observations)
    shown = picture_arm(acting[-1])
    return (two_arm_actions(picks, places, acting),
            lambda: sigmoid_maps(logits[-1, 2 * shown:2 * shown + 2]))


def predict(model: BiFoldModel, config: BiFoldConfig, observations: Sequence[Observation]
            ) -> list[Prediction]:
    """Every arm's maps (the sigmoid, as trained) and read-out, for the image metrics
    (baselines/common/image_metrics.py); the same read-out as `act`."""
    logits, maps = forward(model, config, observations)
    probs = torch.sigmoid(logits).numpy()
    if config.arms != "both":  # one arm, the right: channels (pick, place)
        return [{"right": ArmPrediction(True, HeadMap(a.right.pick, probs[i, 0]),
                                        HeadMap(a.right.place, probs[i, 1]))}
                for i, a in enumerate(heatmap_actions(maps, observations))]
    picks, places, acting = two_arm_readout(logits, maps, config, observations)
    return [{name: ArmPrediction(bool(acting[i, row]),
                                 HeadMap(tuple(map(float, picks[i, row])), probs[i, 2 * row]),
                                 HeadMap(tuple(map(float, places[i, row])),
                                         probs[i, 2 * row + 1]))
             for name, row in (("left", LEFT), ("right", RIGHT))}
            for i in range(len(observations))]


LEARNER = Learner(name="bifold", model=build_model, loss=loss_function, act=act,
                  samples=samples, official=official_names, two_arms=two_arm_config,
                  predict=predict)
