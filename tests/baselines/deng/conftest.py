"""Deng test helpers: flat synthetic cloths seen by the harness's camera, observations and
DengSamples-shaped batches built from them."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("torch_geometric")
pytest.importorskip("transformers")

from harness.camera import Camera
from harness.types import Observation

IMAGE = 224
CLOTH_DEPTH = 0.995  # 5 mm above the table, the camera 1 m up (harness/camera.py)
INSTRUCTIONS = ["Fold the top left corner to the centre.",
                "Fold the cloth in half, from the left to the right."]


def square_cloth(side_px: int, centre: tuple[int, int] = (112, 112)
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(depth, mask) of a flat square cloth `side_px` pixels wide on the table."""
    depth = np.ones((IMAGE, IMAGE), np.float32)
    mask = np.zeros((IMAGE, IMAGE), bool)
    top, left = centre[1] - side_px // 2, centre[0] - side_px // 2
    mask[top:top + side_px, left:left + side_px] = True
    depth[mask] = CLOTH_DEPTH
    return depth, mask


def observation(depth: np.ndarray, mask: np.ndarray, instruction: str = INSTRUCTIONS[0]
                ) -> Observation:
    return Observation(rgb=np.zeros((IMAGE, IMAGE, 3), np.uint8), depth=depth, mask=mask,
                       camera=Camera(), instruction=instruction, task="corner",
                       step_index=0)


def training_batch(config, size: int = 4, seed: int = 0) -> dict:
    """Cloths of several sizes, with pick labels at a cloth pixel and random places."""
    import torch

    from baselines.deng.data import graph_inputs
    from baselines.deng.points import nearest_point, pixel_point

    rng = np.random.default_rng(seed)
    rows = []
    for i in range(size):
        depth, mask = square_cloth(40 + 20 * i)
        depth_input, points, valid = graph_inputs(depth, mask, Camera(), config)
        vs, us = np.nonzero(mask)
        j = rng.integers(len(us))
        pick = np.array([us[j] + 0.5, vs[j] + 0.5], np.float32)
        node = nearest_point(points[valid], pixel_point(pick, depth, Camera()))
        rows.append((depth_input, points, valid, node, pick))
    place = rng.uniform(40, IMAGE - 40, size=(size, 2, 2)).astype(np.float32)
    pick_px = np.zeros((size, 2, 2), np.float32)
    pick_px[:, 1] = [r[4] for r in rows]
    return {"depth_input": torch.from_numpy(np.stack([r[0] for r in rows])),
            "points": torch.from_numpy(np.stack([r[1] for r in rows])),
            "points_valid": torch.from_numpy(np.stack([r[2] for r in rows])),
            "pick_node": torch.tensor([[0, r[3]] for r in rows]),
            "pick_px": torch.from_numpy(pick_px), "place_px": torch.from_numpy(place),
            "arm_active": torch.tensor([[False, True]] * size),
            "instruction": [INSTRUCTIONS[i % 2] for i in range(size)]}


def build_model(config, seed: int):
    """A bare DengModel of `config`, as the method builds it."""
    from baselines.deng.method import DengMethod

    return DengMethod().new_model(config, 0, seed)


def build_policy(config, seed: int = 0):
    """A DengPolicy of the typed `config`."""
    from dataclasses import asdict

    from baselines.deng.method import DengMethod

    return DengMethod().build(asdict(config), seed)


def outputs(policy, observation: Observation):
    """(points, valid, pick logits (arms, N), place logits (arms, H, W)) of one
    observation, as acting computes them."""
    import torch

    from baselines.deng.data import graph_inputs

    depth, points, valid = graph_inputs(observation.depth, observation.mask,
                                        observation.camera, policy.typed_config)
    policy.model.text.remember([observation.instruction])
    with torch.no_grad():
        pick, place = policy.model(torch.from_numpy(depth)[None], torch.from_numpy(points)[None],
                                   torch.from_numpy(valid)[None], [observation.instruction])
    return points, valid, pick[0].float(), place[0].float()


@pytest.fixture(scope="session")
def dg():
    """The helpers above, for test modules (`--import-mode=importlib` puts no conftest on
    the import path)."""
    return SimpleNamespace(square_cloth=square_cloth, observation=observation,
                           training_batch=training_batch, build_model=build_model,
                           build_policy=build_policy, outputs=outputs, IMAGE=IMAGE,
                           INSTRUCTIONS=INSTRUCTIONS)
