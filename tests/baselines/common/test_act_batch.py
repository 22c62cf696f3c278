"""A batched policy acts on many observations in one forward pass, and each action is,
bit for bit, the one acting on that observation alone gives (harness/executors/
episode_servers.py: results may not depend on --workers); baselines/common/policy.py says
how near ties are settled."""

from __future__ import annotations

import dataclasses
from dataclasses import asdict

import pytest
import torch

pytest.importorskip("transformers")

from baselines.common import policy as policy_module
from baselines.common.readout import decision_margins
from baselines.common.synthetic import observations
from harness.methods.registry import get_method

METHODS = ["bifold", "bifold_no_context", "deng", "cliport", "foldsformer"]


def build(name: str):
    if name == "deng":
        pytest.importorskip("torch_geometric")
    method = get_method(name)
    return method.build(asdict(method.presets["tiny"]), seed=0)


def counting_passes(policy) -> list[int]:
    """Make `policy` count its forward passes (calls of its learner's act)."""
    calls = [0]
    act = policy.learner.act

    def counted(*args):
        calls[0] += 1
        return act(*args)

    policy.learner = dataclasses.replace(policy.learner, act=counted)
    return calls


@pytest.mark.parametrize("name", METHODS)
def test_batch_of_eight_acts_as_eight_batches_of_one(name):
    obs = observations(8, seed=3)
    alone = build(name)
    one_at_a_time = [alone.act_batch([o])[0] for o in obs]
    together = build(name)
    passes = counting_passes(together)
    assert together.act_batch(obs) == one_at_a_time
    assert passes[0] == 1 + together.rechecked


@pytest.mark.parametrize("name", METHODS)
def test_batch_noise_stays_far_below_the_margin(name):
    policy = build(name)
    obs = observations(8, seed=3)
    batched = policy.readout(obs)
    for i, observation in enumerate(obs):
        alone = policy.readout([observation])
        for (many, valid), (one, _) in zip(batched.scores, alone.scores, strict=True):
            row = many[i].double()
            keep = torch.ones_like(row, dtype=torch.bool) if valid is None else valid[i]
            scale = max(1.0, float(row[keep].abs().max()))
            noise = float((row - one[0].double())[keep].abs().max()) / scale
            assert noise < policy_module.BATCH_MARGIN / 10, (name, i, noise)


def test_near_ties_are_acted_on_alone(monkeypatch):
    obs = observations(4, seed=5)
    alone = build("bifold")
    expected = [alone.act(o) for o in obs]
    policy = build("bifold")
    passes = counting_passes(policy)
    monkeypatch.setattr(policy_module, "BATCH_MARGIN", float("inf"))  # every one a near tie
    assert policy.act_batch(obs) == expected
    assert policy.rechecked == 4 and passes[0] == 5
    monkeypatch.setattr(policy_module, "BATCH_MARGIN", 0.0)  # none is: one pass in all
    policy.rechecked, passes[0] = 0, 0
    assert len(policy.act_batch(obs)) == 4 and policy.rechecked == 0 and passes[0] == 1


def test_decision_margins_mark_near_ties_and_nans_and_leave_out_padding():
    scores = torch.tensor([[3.0, 1.0, 0.0], [2.0, 2.0 - 1e-6, 0.0], [float("nan"), 1.0, 0.0],
                           [0.5, 0.25, 0.0], [2.0, 2.0, 1.0]])
    margins = decision_margins(scores)
    assert margins[0] == pytest.approx(2.0 / 3.0)  # relative to the largest magnitude
    assert margins[1] < 1e-6
    assert not margins[2] >= 0.0  # NaN: never trusted
    assert margins[3] == pytest.approx(0.25)  # scale at least 1
    assert margins[4] == pytest.approx(0.5)  # a tie at the maximum is one choice
    padded = torch.tensor([[1.0, -1e4, 0.5]])
    valid = torch.tensor([[True, False, True]])
    assert decision_margins(padded, valid)[0] == pytest.approx(0.5)
    assert decision_margins(torch.tensor([[1.0, -1e4]]), torch.tensor([[True, False]]))[0] \
        == float("inf")
