"""Foldsformer's network and policy on synthetic cloths: forward shapes, the subgoal frames
drive the prediction (and empty slots do not), one training step lowers the loss, a
save/load round trip gives identical outputs, the pick lands on the cloth mask, one-line
errors, and the import rule."""

from __future__ import annotations

from dataclasses import asdict, replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.foldsformer.config import PRESETS, FoldsformerConfig  # noqa: E402
from baselines.foldsformer.inputs import (  # noqa: E402
    frame_stack,
    heights,
)
from baselines.foldsformer.loss import loss_function  # noqa: E402
from baselines.foldsformer.method import FoldsformerMethod  # noqa: E402
from harness.camera import Camera  # noqa: E402
from harness.types import Observation  # noqa: E402

TINY = PRESETS["tiny"]
IMAGE = 224
TABLE, CLOTH, FOLDED = 1.0, 0.995, 0.99  # depths: the camera is 1 m up (harness/camera.py)


def square_cloth(side: int, centre: tuple[int, int] = (112, 112), folded: int = 0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(depth, mask) of a flat square cloth `side` px wide, its top `folded` rows two
    layers thick (a fold lying on it)."""
    depth = np.full((IMAGE, IMAGE), TABLE, np.float32)
    mask = np.zeros((IMAGE, IMAGE), bool)
    top, left = centre[1] - side // 2, centre[0] - side // 2
    mask[top:top + side, left:left + side] = True
    depth[mask] = CLOTH
    depth[top:top + folded, left:left + side] = FOLDED
    return depth, mask


def subgoals(count: int, side: int = 100) -> tuple[np.ndarray, ...]:
    """`count` subgoal depths: the cloth folded a little further at every step."""
    return tuple(square_cloth(side, folded=12 * (k + 1))[0] for k in range(count))


def observation(depth: np.ndarray, mask: np.ndarray, goals: tuple[np.ndarray, ...],
                step: int = 0) -> Observation:
    return Observation(rgb=np.zeros((IMAGE, IMAGE, 3), np.uint8), depth=depth, mask=mask,
                       camera=Camera(), instruction="", task="corner", step_index=step,
                       subgoals=goals)


def training_batch(config: FoldsformerConfig, size: int = 4, seed: int = 0) -> dict:
    """FoldsformerSamples-shaped: cloths of several sizes with 2 to 4 subgoals, picks on
    the cloth, places anywhere."""
    rng = np.random.default_rng(seed)
    frames, valid, picks = [], [], []
    for i in range(size):
        depth, mask = square_cloth(60 + 20 * i)
        f, v = frame_stack(depth, subgoals(2 + i % 3, 60 + 20 * i), 1.0,
                           config.height_scale_m, config.subgoal_slots)
        frames.append(f)
        valid.append(v)
        vs, us = np.nonzero(mask)
        j = rng.integers(len(us))
        picks.append([us[j] + 0.5, vs[j] + 0.5])
    pick = np.zeros((size, 2, 2), np.float32)
    pick[:, 1] = picks
    place = rng.uniform(40, IMAGE - 40, size=(size, 2, 2)).astype(np.float32)
    return {"frames": torch.from_numpy(np.stack(frames)),
            "frames_valid": torch.from_numpy(np.stack(valid)),
            "pick_px": torch.from_numpy(pick), "place_px": torch.from_numpy(place)}


def trained_looking(policy, seed: int = 0):
    """The policy with every weight moved off its initial value (a fresh build's zero
    biases and unit norms would hide a weight that fails to load or to matter)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in policy.model.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=g))
    return policy


@pytest.fixture(scope="module")
def policy(ff):
    return trained_looking(ff.build_policy(TINY, seed=0))


def test_forward_shapes_follow_the_input_with_any_number_of_subgoals(ff):
    model = ff.build_model(TINY, 0).eval()
    batch = training_batch(TINY, size=3)
    with torch.no_grad():
        logits = model(batch["frames"], batch["frames_valid"])
        smaller = model(batch["frames"][..., :160, :160], batch["frames_valid"])
    assert batch["frames_valid"].sum(1).tolist() == [2, 3, 4]
    assert logits.shape == (3, 2, IMAGE, IMAGE) and torch.isfinite(logits).all()
    assert smaller.shape == (3, 2, 160, 160)
    with pytest.raises(ValueError, match=r"frames must be \(B, 5, H, W\)") as error:
        model(batch["frames"][:, :3], batch["frames_valid"])
    assert "\n" not in str(error.value)


def test_the_subgoal_frames_drive_the_prediction_and_empty_slots_do_not(ff, policy):
    depth, mask = square_cloth(100)
    goals = subgoals(3)
    base = ff.logits_of(policy, observation(depth, mask, goals))
    # an intermediate subgoal (it reaches the current frame through the temporal and
    # cross attention only) and the final one (also read by the decoders)
    for k in (0, 2):
        changed = list(goals)
        changed[k] = square_cloth(100, folded=60)[0]
        other = ff.logits_of(policy, observation(depth, mask, tuple(changed)))
        assert (other - base).abs().max() > 1e-3, f"subgoal {k} changed nothing"
    assert (ff.logits_of(policy, observation(depth, mask, goals[:2])) - base).abs().max() > 1e-3
    # what lies in an empty slot is masked out: noise there changes nothing
    frames, valid = frame_stack(depth, goals, 1.0, TINY.height_scale_m, TINY.subgoal_slots)
    noisy = frames.copy()
    noisy[4] = np.random.default_rng(0).uniform(0, 3, noisy[4].shape)
    with torch.no_grad():
        clean = policy.model(torch.from_numpy(frames)[None], torch.from_numpy(valid)[None])
        dirty = policy.model(torch.from_numpy(noisy)[None], torch.from_numpy(valid)[None])
    assert torch.allclose(clean, dirty, atol=1e-6)
    assert torch.allclose(clean[0], base, atol=1e-6)  # act's input is this frame stack


def test_one_training_step_lowers_the_loss_on_a_fixed_batch(ff, one_step):
    model = ff.build_model(TINY, 0).train()
    before, after = one_step(model, loss_function(TINY), training_batch(TINY, seed=1), TINY.lr)
    block = model.blocks[0]
    for name, module in [("patch embedding", model.patch_embed),
                         ("spatial attention", block.spatial.in_proj_weight),
                         ("temporal attention", block.temporal.in_proj_weight),
                         ("cross attention", block.cross.in_proj_weight),
                         ("pick decoder", model.pick.convs[0]),
                         ("place decoder", model.place.convs[-1])]:
        weight = module if isinstance(module, torch.Tensor) else module.weight
        assert weight.grad.abs().sum() > 0, name
    assert after < before


def test_the_loss_is_the_sum_of_the_two_gaussian_bces():
    from baselines.common.heatmaps import gaussian_targets

    batch = training_batch(TINY, size=2, seed=2)
    target = torch.stack([gaussian_targets(batch[k][:, 1], IMAGE, IMAGE, TINY.sigma_px)
                          for k in ("pick_px", "place_px")], 1)

    class Fixed(torch.nn.Module):
        def __init__(self, logits):
            super().__init__()
            self.logits = logits

        def forward(self, frames, frames_valid):
            return self.logits

    loss_fn = loss_function(TINY)
    clipped = target.clamp(1e-4, 1 - 1e-4)
    good, bad = (loss_fn(Fixed(torch.logit(t)), batch) for t in (clipped, 1 - clipped))
    assert good < bad
    bce = torch.nn.functional.binary_cross_entropy
    assert torch.allclose(good, bce(clipped[:, 0], target[:, 0])
                          + bce(clipped[:, 1], target[:, 1]), atol=1e-5)


def test_save_and_load_give_identical_outputs(ff, tmp_path):
    policy = trained_looking(ff.build_policy(TINY, seed=5), seed=1)
    obs = observation(*square_cloth(90), subgoals(4))
    before = ff.logits_of(policy, obs)
    action = policy.act(obs)
    policy.save(tmp_path)
    loaded = FoldsformerMethod().load(tmp_path)
    assert torch.equal(ff.logits_of(loaded, obs), before)
    assert loaded.act(obs) == action
    assert loaded.config == ff.load_policy(tmp_path).config == asdict(TINY)
    assert not torch.equal(ff.logits_of(ff.build_policy(TINY, seed=5), obs), before)
    # the same seed builds the same network
    assert torch.equal(ff.logits_of(ff.build_policy(TINY, seed=5), obs),
                       ff.logits_of(ff.build_policy(TINY, seed=5), obs))


def test_the_pick_lands_on_the_cloth_mask(ff, policy):
    depth, mask = square_cloth(100)
    goals = subgoals(3)
    logits = ff.logits_of(policy, observation(depth, mask, goals))
    row, col = divmod(int(logits[0].argmax()), IMAGE)
    # a small cloth in the quadrant opposite the unconstrained pick argmax
    far = np.zeros_like(mask)
    r0 = 20 if row >= IMAGE // 2 else IMAGE - 26
    c0 = 20 if col >= IMAGE // 2 else IMAGE - 26
    far[r0:r0 + 6, c0:c0 + 6] = True
    obs = observation(depth, far, goals)
    action = policy.act(obs)
    (u, v), (pu, pv) = action.right.pick, action.right.place
    assert action.left is None
    assert far[int(v), int(u)], "the pick must lie on the cloth mask"
    rows, cols = np.nonzero(far)
    assert (int(v) - row) ** 2 + (int(u) - col) ** 2 == ((rows - row) ** 2
                                                        + (cols - col) ** 2).min()
    assert ff.logits_of(policy, obs)[1, int(pv), int(pu)] == ff.logits_of(policy, obs)[1].max()
    maps = policy.last_heatmaps()
    assert maps["pick"].shape == maps["place"].shape == mask.shape


def test_act_batch_is_act_per_observation(policy):
    observations = [observation(*square_cloth(60 + 20 * i), subgoals(2 + i)) for i in range(3)]
    assert policy.act_batch(observations) == [policy.act(o) for o in observations]


def test_the_frame_stack_holds_heights_and_marks_the_filled_slots():
    depth, mask = square_cloth(100, folded=10)
    frames, valid = frame_stack(depth, subgoals(2), 1.0, 0.02, 4)
    assert frames.shape == (5, IMAGE, IMAGE) and frames.dtype == np.float32
    assert valid.tolist() == [True, True, False, False]
    assert np.all(frames[0][~mask] == 0)  # the table
    assert np.allclose(frames[0][mask & (depth == CLOTH)], 0.005 / 0.02)
    assert np.allclose(frames[0].max(), 0.01 / 0.02)  # two layers
    assert np.array_equal(frames[2], heights(subgoals(2)[1], 1.0, 0.02))
    assert not frames[3:].any()


@pytest.mark.parametrize("goals, message", [
    ((), "needs the subgoal frames of the episode"),
    (subgoals(5), "has 5 subgoal frames; this model takes at most 4"),
    ((np.ones((10, 10), np.float32),), r"subgoal 0 is \(10, 10\)"),
])
def test_bad_subgoals_are_one_line_errors(policy, goals, message):
    with pytest.raises(ValueError, match=message) as error:
        policy.act(observation(*square_cloth(100), goals))
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("changes, message", [
    ({"image_size": 100}, "image_size 100 is not a multiple of patch_size 16"),
    ({"patch_size": 12, "image_size": 120}, "patch_size must be a power of two"),
    ({"width": 30, "heads": 4}, "width 30 is not a multiple of heads 4"),
    ({"drop_path": 1.0}, r"drop_path must be in \[0, 1\)"),
    ({"subgoal_slots": 0}, "subgoal_slots must be at least 1"),
])
def test_bad_options_are_one_line_errors(changes, message):
    with pytest.raises(ValueError, match=message) as error:
        replace(TINY, **changes)
    assert "\n" not in str(error.value)


def test_the_paper_preset_is_the_published_model():
    paper = PRESETS["paper"]
    assert (paper.image_size, paper.patch_size, paper.width, paper.layers, paper.heads,
            paper.mlp_ratio, paper.drop_path) == (224, 16, 256, 8, 16, 4.0, 0.1)
    assert (paper.epochs, paper.batch_size, paper.lr, paper.sigma_px) == (20, 12, 1e-4, 5.0)
    for name in ("tiny", "small", "paper"):
        assert PRESETS[name].subgoal_slots == 4  # Corner and the T-shirt have 4 steps


def test_the_method_declares_usi_and_ut_not_applicable():
    method = FoldsformerMethod()
    assert set(method.not_applicable_splits) == {"usi", "ut"}
    assert all(method.not_applicable_splits.values())  # each with its reason
    # the context reaches back to step 0 (the official layout's first frame), unread otherwise
    assert method.needs_training and method.batched and method.context_frames == 3
    assert method.default_preset == "small" and set(method.presets) == {"tiny", "small",
                                                                       "paper"}


def test_no_module_imports_the_protocol(import_rules):
    import_rules.check_package("baselines.foldsformer",
                               {"config", "inputs", "data", "model", "loss", "learner",
                                "method"})


def test_the_method_module_imports_no_torch(import_rules):
    assert "torch" not in import_rules.loaded("baselines.foldsformer.method")
