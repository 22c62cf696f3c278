"""act_batch gives, bit for bit, the actions and maps of acting on each observation alone
(harness/methods/base.py: results may not depend on --workers), in one forward pass per
`PASS_BATCH` observations; baselines/common/policy.py says how."""

from __future__ import annotations

import functools
from dataclasses import asdict

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.common.policy import PASS_BATCH
from baselines.common.synthetic import observations
from harness.methods.registry import get_method

METHODS = ["bifold", "deng", "cliport", "foldsformer"]


@functools.cache
def _built(name: str):
    method = get_method(name)
    return method.build(asdict(method.presets["tiny"]), seed=0)


def tiny_policy(name: str):
    """The method's tiny policy, built once for the module: a learned policy keeps no
    state between calls but its last maps (baselines/common/policy.py)."""
    if name == "deng":
        pytest.importorskip("torch_geometric")
    return _built(name)


def maps(policy) -> dict[str, np.ndarray]:
    return {key: np.array(policy.last_heatmaps()[key]) for key in ("pick", "place")}


def same_maps(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return all(np.array_equal(a[key], b[key]) for key in a)


@pytest.mark.parametrize("name", METHODS)
def test_batch_of_eight_acts_as_eight_batches_of_one(name):
    obs = observations(PASS_BATCH, seed=3)
    policy = tiny_policy(name)
    one_at_a_time = [policy.act_batch([o])[0] for o in obs]
    alone = maps(policy)  # the last observation's maps, acted on alone
    assert policy.act_batch(obs) == one_at_a_time
    assert same_maps(maps(policy), alone)


@pytest.mark.parametrize("name", METHODS)
def test_one_forward_pass_per_eight_observations(name, monkeypatch):
    policy = tiny_policy(name)
    passes: list[int] = []
    forward = policy.forward
    monkeypatch.setattr(policy, "forward", lambda batch: passes.append(len(batch))
                        or forward(batch))
    policy.act_batch(observations(PASS_BATCH + 1, seed=5))
    assert passes == [PASS_BATCH, PASS_BATCH]  # 8, then 1 filled up to 8


@pytest.mark.parametrize("name", ["bifold", "deng"])
def test_an_observations_maps_do_not_depend_on_its_batch_mates(name):
    obs = observations(2 * PASS_BATCH, seed=7)
    policy = tiny_policy(name)
    policy.act_batch(obs[1:PASS_BATCH] + obs[:1])
    with_some = maps(policy)
    policy.act_batch(obs[PASS_BATCH:2 * PASS_BATCH - 1] + obs[:1])
    with_others = maps(policy)
    policy.act_batch(obs[:1])
    assert same_maps(with_some, with_others) and same_maps(with_some, maps(policy))
