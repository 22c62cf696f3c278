"""A flat cloth is visible in SoftGym's units: Deng et al.'s agent mask finds it.

Their agent masks the cloth as `depth <= 0.996` (Policy/agent.py, `get_mask`) and their
files hold `(depth * 255).astype(uint8)` (create_dataset.py). Our resting cloth is 1.7 mm
up, inside both thresholds of the ground; the compat layer reports it where FleX rests it
(harness/compat/softgym/conversions.py, "Heights"). Checked on the flat cloth of every
task, in `ClothEnv.render_image()` and in `export-softgym`'s pickle.
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.camera import Camera
from harness.compat.softgym import pyflex
from harness.compat.softgym.cloth_env import ClothEnv
from harness.compat.softgym.conversions import FLEX_REST_HEIGHT
from harness.compat.softgym.deng_dataset import export_deng
from harness.data import DatasetWriter, DemoDataset, DemoEpisode, DemoStep
from harness.sim.initial_states import initial_cloth
from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.reference_episodes import tiny
from tasks import get_task, list_tasks

FLAT_TASKS = [t for t in list_tasks()
              if get_task(t).plan("train", 0).cloth.kind in ("square", "rectangle")]


def their_mask(depth: np.ndarray) -> np.ndarray:
    return np.asarray(depth) <= 0.996


def found(mask: np.ndarray, cloth: np.ndarray) -> float:
    """The share of the cloth's pixels that `mask` finds."""
    return float((mask & cloth).sum()) / float(cloth.sum())


@pytest.mark.parametrize("task", FLAT_TASKS)
def test_their_threshold_finds_the_flat_cloth_in_render_image(task, make_task_start):
    env = ClothEnv(gui=False, cloth3d=False, sim_preset="tiny")
    try:
        env.reset(*make_task_start(task))
        _, depth = env.render_image()
        cloth = env.scene.render().mask
        heights = pyflex.get_positions().reshape(-1, 4)[:, 1]
    finally:
        env.close()
    assert found(their_mask(depth), cloth) >= 0.95
    assert not their_mask(depth)[~cloth].any()
    assert np.all(depth[~cloth] == np.float32(env.scene.camera.eye_height))
    assert np.median(heights) == pytest.approx(FLEX_REST_HEIGHT, abs=1.5e-3)  # FleX's 5 mm
    d8 = (depth * 255).astype(np.uint8)
    assert (d8[cloth] < d8[~cloth].min()).mean() >= 0.95  # their PNGs show it


def test_their_threshold_finds_the_flat_cloth_in_the_export(tmp_path):
    """Every task's first frame, as the harness renders it, exported and read back as
    their loader and agent read it."""
    camera = Camera()
    config = tiny()
    masks = []
    with DatasetWriter(tmp_path / "flat", {"test": True}, {}) as writer:
        for seed, task in enumerate(list_tasks()):
            mesh = initial_cloth(get_task(task).plan("train", 0).cloth, config, tmp_path)
            with PyBulletClothSim(config) as sim:
                sim.load_cloth(mesh)
                frame = sim.render(camera)
            masks.append(frame.mask)
            step = DemoStep.one_arm(
                "right", np.zeros(2), np.zeros(2), np.zeros(3), np.zeros(3),
                instruction="fold", subtask="", index=0, training=True, rgb=frame.rgb,
                depth=frame.depth, mask=frame.mask, positions_before=np.zeros((0, 3)),
                positions_after=np.zeros((0, 3)))
            writer.add_episode(DemoEpisode(
                task=f"flat-{task}", subtask="", split="train", seed=seed,
                camera=camera.to_dict(), steps=(step,), final_rgb=frame.rgb,
                final_depth=frame.depth, final_mask=frame.mask))
    exported = export_deng(DemoDataset(tmp_path / "flat"))
    assert len(exported["depth"]) == len(masks)
    for d8, cloth in zip(exported["depth"], masks, strict=True):
        depth = d8.astype(np.float32) / 255.0  # their loader (utils/dataset.py)
        assert found(their_mask(depth), cloth) >= 0.95
        assert (d8[~cloth] == 255).all() and (d8 < 255).sum() >= 0.95 * cloth.sum()
