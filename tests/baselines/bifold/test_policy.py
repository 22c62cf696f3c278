"""Acting with BiFold: the pick snapped to the cloth mask, a paraphrase no template holds,
batched acting, and a save/load round trip through the registered methods."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.bifold.method import BiFoldMethod, BiFoldNoContextMethod  # noqa: E402
from harness.methods.registry import get_method  # noqa: E402

PARAPHRASE = "Please take the top-left corner and bring it to the middle"
PROTOCOL = Path(__file__).resolve().parents[3] / "tasks" / "data" / "deng_task_protocol.json"


@pytest.fixture(scope="module")
def policy(bf):
    return bf.build_policy(bf.tiny(), 3, seed=0)


def _far_mask(logits: torch.Tensor) -> np.ndarray:
    """A 6 x 6 px mask in the image quadrant opposite the unconstrained pick argmax."""
    h, w = logits.shape[-2:]
    row, col = divmod(int(logits[0].argmax()), w)
    r0 = 20 if row >= h // 2 else h - 26
    c0 = 20 if col >= w // 2 else w - 26
    mask = np.zeros((h, w), bool)
    mask[r0:r0 + 6, c0:c0 + 6] = True
    assert not mask[row, col]
    return mask


def _check_on_mask(bf, policy, obs):
    """The pick is on the mask, at the mask pixel nearest the heatmap's own argmax (the
    network's choice moved as little as possible, baselines/common/heatmaps.py); the
    place is the place heatmap's argmax, anywhere."""
    action = policy.act(obs)
    (u, v), (pu, pv) = action.right.pick, action.right.place
    assert action.left is None
    assert obs.mask[int(v), int(u)], "the pick must lie on the cloth mask"
    logits = bf.logits_of(policy, obs)
    w = logits.shape[-1]
    row, col = divmod(int(logits[0].argmax()), w)
    rows, cols = np.nonzero(obs.mask)
    nearest = ((rows - row) ** 2 + (cols - col) ** 2).min()
    assert (int(v) - row) ** 2 + (int(u) - col) ** 2 == nearest
    assert logits[1, int(pv), int(pu)] == logits[1].max()
    return action


def test_the_pick_lands_on_the_mask(bf, policy):
    obs = bf.observation(bf.INSTRUCTIONS[0])
    logits = bf.logits_of(policy, obs)
    _check_on_mask(bf, policy, bf.observation(bf.INSTRUCTIONS[0], mask=_far_mask(logits)))
    # a mask that holds the argmax leaves the pick where the network put it
    row, col = divmod(int(logits[0].argmax()), logits.shape[-1])
    mask = np.zeros(obs.mask.shape, bool)
    mask[max(row - 2, 0):row + 3, max(col - 2, 0):col + 3] = True
    action = policy.act(bf.observation(bf.INSTRUCTIONS[0], mask=mask))
    assert action.right.pick == (col + 0.5, row + 0.5)


def test_the_picture_hook_gives_the_last_actions_heatmaps(bf, policy):
    obs = bf.observation(bf.INSTRUCTIONS[0])
    action = policy.act(obs)
    maps = policy.last_heatmaps()
    assert maps["pick"].shape == maps["place"].shape == obs.mask.shape
    row, col = np.unravel_index(np.argmax(maps["place"]), maps["place"].shape)
    assert action.right.place == (col + 0.5, row + 0.5)  # the place is the map's argmax


def _template_strings(value) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for v in value.values() for s in _template_strings(v)]
    if isinstance(value, list):
        return [s for v in value for s in _template_strings(v)]
    return []


def test_a_held_out_paraphrase_still_gives_an_action_on_the_mask(bf, policy):
    templates = [s.lower() for s in _template_strings(json.loads(PROTOCOL.read_text()))]
    assert len(templates) > 20
    for phrase in ("please take", "bring it to the middle", "top-left"):
        assert not any(phrase in t for t in templates), phrase
    obs = bf.observation(PARAPHRASE)
    mask = _far_mask(bf.logits_of(policy, obs))
    obs = bf.observation(PARAPHRASE, mask=mask)
    action = _check_on_mask(bf, policy, obs)
    assert all(np.isfinite(action.right.pick + action.right.place))
    # the words matter: a template instruction gives other heatmaps
    other = bf.observation(bf.INSTRUCTIONS[0], mask=mask)
    assert (bf.logits_of(policy, obs) - bf.logits_of(policy, other)).abs().max() > 1e-4


def test_act_batch_is_act_per_observation(bf, policy):
    observations = [bf.observation(bf.INSTRUCTIONS[i % 2], context=i, seed=i)
                    for i in (0, 1, 3)]
    assert policy.act_batch(observations) == [policy.act(o) for o in observations]


@pytest.mark.parametrize("method_class,frames", [(BiFoldMethod, 3),
                                                 (BiFoldNoContextMethod, 0)])
def test_save_and_load_give_identical_outputs(bf, tmp_path, method_class, frames):
    policy = bf.build_policy(bf.tiny(), frames, seed=5)
    with torch.no_grad():  # weights no fresh build has: loading must really restore them
        for p in policy.model.parameters():
            p.add_(0.01 * torch.randn_like(p))
    obs = bf.observation(PARAPHRASE, seed=3)
    before = bf.logits_of(policy, obs)
    policy.save(tmp_path)
    loaded = method_class().load(tmp_path)
    assert loaded.model.context_frames == frames
    assert torch.equal(bf.logits_of(loaded, obs), before)
    assert loaded.act(obs) == policy.act(obs)
    fresh = bf.build_policy(bf.tiny(), frames, seed=0)
    assert not torch.equal(bf.logits_of(fresh, obs), before)
    assert bf.load_policy(tmp_path).config == policy.config


def test_both_methods_are_registered():
    for name, frames in (("bifold", 3), ("bifold_no_context", 0)):
        method = get_method(name)
        assert method.context_frames == frames
        assert method.needs_training and method.batched
        assert method.default_preset == "small"
