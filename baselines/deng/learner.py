"""Deng et al.'s parts for the shared skeleton (baselines/common/learned.py): the network
(model.py), its loss (loss.py), its samples (data.py), and acting: one forward pass, then
the pick is the most likely sampled point, mapped back to a pixel through the
observation's camera (and onto the cloth mask, unless pick_snap is "none", as the
official agent leaves it), the place the argmax of the place heatmap, unconstrained (per
arm with two arms, the acting arms chosen as baselines/common/arms.py says);
`official_names` (official.py) renames weights the official code saved."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from baselines.common.arms import acting_rows, picture_arm, two_arm_actions
from baselines.common.heatmaps import argmax_pixels, pixel_softmax
from baselines.common.image_metrics import ArmPrediction, HeadMap, Prediction
from baselines.common.learner import Learner
from baselines.common.readout import LEFT, RIGHT, Maps
from baselines.deng.config import DengConfig, two_arm_config
from baselines.deng.data import DengSamples, graph_inputs
from baselines.deng.loss import loss_function
from baselines.deng.model import DengModel
from baselines.deng.official import official_names
from baselines.deng.points import points_to_pixels, snap_to_mask
from harness.types import Action, Observation


def build_model(config: DengConfig, context_frames: int, loading: bool) -> DengModel:
    """A loaded model's pretrained graph encoder comes from its checkpoint, not its file."""
    return DengModel(config, load_pretrained=not loading)


def picture_maps(config: DengConfig, observation: Observation, points: np.ndarray,
                 valid: np.ndarray, pick: torch.Tensor, place: torch.Tensor) -> Maps:
    """Pick probabilities splatted at the points' pixels, and the place map as trained: a
    sigmoid per pixel, or a softmax over the pixels with `place_loss` "cross_entropy"."""
    h, w = observation.depth.shape
    pick_map = np.zeros((h, w), np.float32)
    probs = torch.softmax(pick, 0).numpy()
    uv = points_to_pixels(points[valid], observation.camera).astype(int)
    np.maximum.at(pick_map, (uv[:, 1], uv[:, 0]), probs[valid])
    if config.place_loss == "cross_entropy":
        place_map = pixel_softmax(place)
    else:
        place_map = torch.sigmoid(place)
    return {"pick": pick_map, "place": place_map.numpy()}


def forward(model: DengModel, config: DengConfig, observations: Sequence[Observation]
            ) -> tuple[list, torch.Tensor, torch.Tensor]:
    """(graph inputs per observation, pick logits (B, arms, N), place logits (B, arms, H,
    W)) of one forward pass, on the CPU."""
    graphs = [graph_inputs(o.depth, o.mask, o.camera, config) for o in observations]
    depth, points, valid = (torch.from_numpy(np.stack(part)) for part in zip(*graphs, strict=True))
    device = next(model.parameters()).device
    pick, place = model(depth.to(device), points.to(device), valid.to(device),
                        [o.instruction for o in observations])
    return graphs, pick.float().cpu(), place.float().cpu()


def act(model: DengModel, config: DengConfig, observations: Sequence[Observation]):
    graphs, pick, place = forward(model, config, observations)
    if config.arms == 2:
        return two_arm_act(config, observations, graphs, pick, place)
    pick, place = pick[:, 0], place[:, 0]
    targets = argmax_pixels(place)
    actions = []
    for i, observation in enumerate(observations):
        uv = pick_pixel(config, observation, graphs[i][1], int(torch.argmax(pick[i])))
        actions.append(Action.single(uv, tuple(map(float, targets[i]))))
    last = len(observations) - 1
    return actions, lambda: picture_maps(config, observations[last], graphs[last][1],
                                         graphs[last][2], pick[last], place[last])


def pick_pixel(config: DengConfig, observation: Observation, points: np.ndarray,
               node: int) -> tuple[float, float]:
    """The pixel of sampled point `node`, snapped onto the cloth mask unless pick_snap is
    "none"."""
    uv = points_to_pixels(points[node], observation.camera)
    if config.pick_snap == "mask":
        uv = snap_to_mask(uv, observation.mask)
    return float(uv[0]), float(uv[1])


def two_arm_readout(config: DengConfig, observations: Sequence[Observation], graphs: list,
                    pick: torch.Tensor, place: torch.Tensor
                    ) -> tuple[np.ndarray, torch.Tensor, torch.Tensor]:
    """(picks, places) (B, 2, 2) per arm (left, right) and (B, 2) acting arms from (B, 2,
    N) pick logits and (B, 2, H, W) place logits: the most likely point and the place
    argmax; the acting arms by `idle_maps` (the official confidence: the chosen point's
    sigmoid, baselines/common/arms.py)."""
    nodes = pick.argmax(-1)  # (B, 2)
    confidence = torch.sigmoid(pick.gather(-1, nodes[..., None])[..., 0])
    acting = acting_rows(config.idle_maps, confidence, config.arm_threshold,
                         [o.instruction for o in observations])
    picks = np.array([[pick_pixel(config, o, graphs[i][1], int(nodes[i, arm]))
                       for arm in (LEFT, RIGHT)] for i, o in enumerate(observations)])
    places = torch.stack([argmax_pixels(place[:, arm]) for arm in (LEFT, RIGHT)], 1)
    return picks, places, acting


def two_arm_act(config: DengConfig, observations: Sequence[Observation], graphs: list,
                pick: torch.Tensor, place: torch.Tensor):
    """Actions from two-arm logits (`two_arm_readout`); the picture hook shows an acting
    arm's maps."""
    picks, places, acting = two_arm_readout(config, observations, graphs, pick, place)
    last = len(observations) - 1
    shown = picture_arm(acting[last])
    return two_arm_actions(picks, places, acting), lambda: picture_maps(
        config, observations[last], graphs[last][1], graphs[last][2], pick[last, shown],
        place[last, shown])


ARM_ROWS = {"left": LEFT, "right": RIGHT}


def predict(model: DengModel, config: DengConfig, observations: Sequence[Observation]
            ) -> list[Prediction]:
    """Every arm's scores and read-out, for the image metrics (baselines/common/
    image_metrics.py): the pick scored over the sampled points (the paper's "point
    cloud-based point selection", its pixels the candidates), the place over pixels; the
    same read-out as `act`."""
    graphs, pick, place = forward(model, config, observations)
    if config.arms == 2:
        picks, places, acting = two_arm_readout(config, observations, graphs, pick, place)
        heads = (("left", LEFT), ("right", RIGHT))  # head index = arm row
    else:  # one head, the right arm's
        picks = np.array([[(0.0, 0.0), pick_pixel(config, o, graphs[i][1],
                                                  int(torch.argmax(pick[i, 0])))]
                          for i, o in enumerate(observations)])
        places = torch.stack([torch.zeros(len(observations), 2), argmax_pixels(place[:, 0])], 1)
        acting = torch.tensor([[False, True]] * len(observations))
        heads = (("right", 0),)
    predictions = []
    for i, observation in enumerate(observations):
        points, valid = graphs[i][1], graphs[i][2]
        candidates = points_to_pixels(points[valid], observation.camera)
        prediction = {}
        for name, head in heads:
            arm = ARM_ROWS[name]
            prediction[name] = ArmPrediction(
                bool(acting[i, arm]),
                HeadMap(tuple(map(float, picks[i, arm])),
                        pick[i, head].numpy()[valid], candidates),
                HeadMap(tuple(map(float, places[i, arm])), place[i, head].numpy()))
        predictions.append(prediction)
    return predictions


LEARNER = Learner(name="deng", model=build_model, loss=loss_function, act=act,
                  samples=DengSamples, reads_rgb=False, official=official_names,
                  two_arms=two_arm_config, predict=predict)
