"""act_batch gives, bit for bit, the actions and maps of acting on each observation alone
(harness/methods/base.py: results may not depend on --workers); baselines/common/policy.py
says why that takes one forward pass per observation."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.common.synthetic import observations
from harness.methods.registry import get_method


@pytest.mark.parametrize("name", ["bifold", "deng", "cliport", "foldsformer"])
def test_batch_of_eight_acts_as_eight_batches_of_one(name):
    if name == "deng":
        pytest.importorskip("torch_geometric")
    method = get_method(name)
    config = asdict(method.presets["tiny"])
    obs = observations(8, seed=3)
    alone = method.build(config, seed=0)
    one_at_a_time = [alone.act_batch([o])[0] for o in obs]
    together = method.build(config, seed=0)
    assert together.act_batch(obs) == one_at_a_time
    for key in ("pick", "place"):  # the last observation's maps: the same logits
        assert np.array_equal(together.last_heatmaps()[key], alone.last_heatmaps()[key])
