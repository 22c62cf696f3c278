"""Demonstrations: real oracle rollouts on disk, byte-identical for the same seed."""

from __future__ import annotations

import numpy as np
import pytest

from harness.data import DatasetError, DemoDataset
from harness.demos import DemoConfig, generate_demos
from tasks import get_task


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_demo_dataset_is_deterministic_and_readable(tmp_path, shared_cache):
    config = dict(task="tshirt", episodes=2, seed=0, sim_preset="tiny", cache_dir=shared_cache,
                  progress=False, workers=2)
    first = generate_demos(DemoConfig(**config, out=tmp_path / "a"))
    second = generate_demos(DemoConfig(**config, out=tmp_path / "b"))
    assert _files(first) == _files(second)

    data = DemoDataset(first)
    assert len(data) == 2
    unseen = set(get_task("tshirt").unseen_subtasks)
    for _, _, step in data.steps():
        assert step.subtask not in unseen
        assert step.rgb.shape == (224, 224, 3) and step.mask.any()
        # the picked pixel lies on the cloth the step saw (oracle picks keypoints), within
        # 2 px (7 mm from 1.0 m): a garment's corner vertex can sit on the outline's edge
        u, v = np.floor(step.pick_px).astype(int)
        assert step.mask[max(v - 2, 0):v + 3, max(u - 2, 0):u + 3].any()
        assert not np.allclose(step.positions_before, step.positions_after)


def test_cached_dataset_with_other_parameters_is_refused(tmp_path, shared_cache):
    out = tmp_path / "demos"
    generate_demos(DemoConfig(task="corner", episodes=1, sim_preset="tiny",
                              cache_dir=shared_cache, out=out, progress=False))
    with pytest.raises(DatasetError, match="episodes"):
        generate_demos(DemoConfig(task="corner", episodes=2, sim_preset="tiny",
                                  cache_dir=shared_cache, out=out, progress=False))
