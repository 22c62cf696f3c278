"""Foldsformer test helpers: the method's model and policy as acting builds them, and the
logits acting computes (`--import-mode=importlib` puts no conftest on the import path, so
test modules take them through the `ff` fixture)."""

from __future__ import annotations

from dataclasses import asdict
from types import SimpleNamespace

import pytest

pytest.importorskip("torch")


def build_model(config, seed: int):
    from baselines.foldsformer.method import FoldsformerMethod

    return FoldsformerMethod().new_model(config, 0, seed)


def build_policy(config, seed: int = 0):
    from baselines.foldsformer.method import FoldsformerMethod

    return FoldsformerMethod().build(asdict(config), seed)


def load_policy(directory):
    from baselines.foldsformer.method import FoldsformerMethod

    return FoldsformerMethod().load(directory)


def logits_of(policy, observation):
    """(2, H, W) logits of one observation, as acting computes them."""
    import torch

    from baselines.foldsformer.inputs import observation_frames

    frames, valid = observation_frames([observation], policy.typed_config.height_scale_m,
                                       policy.typed_config.subgoal_slots)
    with torch.no_grad():
        return policy.model(torch.from_numpy(frames), torch.from_numpy(valid))[0].float()


@pytest.fixture(scope="session")
def ff():
    return SimpleNamespace(build_model=build_model, build_policy=build_policy,
                           load_policy=load_policy, logits_of=logits_of)
