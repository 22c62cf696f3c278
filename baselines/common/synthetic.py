"""Synthetic observations for checking and timing acting without a simulator: square
cloths of several sizes and places on the table, seen by the harness's default camera,
with random colours, context keyframes, subgoal frames and instructions. The act_batch
tests (tests/baselines/common/test_act_batch.py) and benchmarks/act_throughput.py share them.
"""

from __future__ import annotations

import numpy as np

from harness.camera import Camera
from harness.types import Keyframe, Observation

IMAGE = 224
CLOTH_DEPTH = 0.995  # 5 mm above the table, the camera 1 m up (harness/camera.py)
INSTRUCTIONS = ("Fold the top left corner to the centre.",
                "Fold the cloth in half, from the left to the right.",
                "Fold the bottom right corner to the top left corner.")


def observations(count: int, seed: int = 0, context: int = 3,
                 subgoals: int = 2) -> list[Observation]:
    """`count` different observations, each with `context` keyframes (some fewer) and
    `subgoals` subgoal frames."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        side = int(rng.integers(40, 140))
        top, left = (int(x) for x in rng.integers(10, IMAGE - side - 10, size=2))
        mask = np.zeros((IMAGE, IMAGE), bool)
        mask[top:top + side, left:left + side] = True
        depth = np.ones((IMAGE, IMAGE), np.float32)
        depth[mask] = CLOTH_DEPTH - rng.uniform(0, 0.01, size=int(mask.sum()))
        rgb = rng.integers(0, 256, (IMAGE, IMAGE, 3), dtype=np.uint8)
        instruction = INSTRUCTIONS[i % len(INSTRUCTIONS)]
        frames = tuple(Keyframe(rng.integers(0, 256, (IMAGE, IMAGE, 3), dtype=np.uint8),
                                depth, mask, instruction)
                       for _ in range(i % (context + 1)))
        goals = tuple(np.where(mask, CLOTH_DEPTH - 0.005 * (k + 1), 1.0).astype(np.float32)
                      for k in range(subgoals))
        out.append(Observation(rgb=rgb, depth=depth, mask=mask, camera=Camera(),
                               instruction=instruction, task="corner", step_index=i % 4,
                               context=frames, subgoals=goals, episode_seed=i))
    return out
