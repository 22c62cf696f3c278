"""baselines/common/data.py: the demo reader as a torch Dataset of evaluation's inputs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.common.data import DemoTorchDataset, validation_episodes  # noqa: E402
from harness.data import DatasetWriter, DemoDataset, DemoEpisode, DemoStep  # noqa: E402
from harness.protocol.demo_observations import demo_observation  # noqa: E402

H = W = 32
MARK = (20.5, 16.5)  # a pixel centre: column 20, row 16


def _frame(rng: np.random.Generator, marked: bool = False) -> tuple:
    rgb = rng.integers(0, 200, (H, W, 3), dtype=np.uint8)
    depth = np.full((H, W), 1.0, np.float32)
    mask = np.zeros((H, W), bool)
    if marked:  # one cloth pixel under the pick label
        col, row = int(MARK[0]), int(MARK[1])
        depth[row, col], mask[row, col] = 0.5, True
    return rgb, depth, mask


def _episode(rng: np.random.Generator, task: str, seed: int, training: list[bool]
             ) -> DemoEpisode:
    steps = []
    for k, teach in enumerate(training):
        rgb, depth, mask = _frame(rng, marked=True)
        steps.append(DemoStep.one_arm(
            "right", MARK, (8.5, 8.5), np.zeros(3), np.ones(3),
            instruction=f"{task} step {k}", subtask=f"s{k}", index=k, training=teach,
            rgb=rgb, depth=depth + 0.01 * k, mask=mask, positions_before=np.zeros((4, 3)),
            positions_after=np.ones((4, 3))))
    rgb, depth, mask = _frame(rng)
    return DemoEpisode(task=task, subtask="s", split="train", seed=seed,
                       camera={"width": W, "height": H}, steps=tuple(steps),
                       final_rgb=rgb, final_depth=depth + 0.2, final_mask=mask)


def _dataset(path, task: str, episodes: int, training: list[bool]) -> DemoDataset:
    rng = np.random.default_rng(len(task))
    with DatasetWriter(path, {"task": task}, {}) as writer:
        for e in range(episodes):
            writer.add_episode(_episode(rng, task, e, training))
    return DemoDataset(path)


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory):
    """The directory of tests/harness/conftest.py's `shared_cache` (same rule), so a run
    of both reuses one tiny dataset and cached initial states."""
    root = tmp_path_factory.getbasetemp()
    base = root.parent if root.name.startswith("popen-gw") else root
    path = base / "shared-fold-harness-cache"
    path.mkdir(exist_ok=True)
    return path


@pytest.fixture
def two_tasks(tmp_path) -> list[DemoDataset]:
    # corner: 3 steps, the middle one held out (oracle-performed); half: 2 steps
    return [_dataset(tmp_path / "corner", "corner", 3, [True, False, True]),
            _dataset(tmp_path / "half", "half", 2, [True, True])]


def test_tasks_are_mixed_and_windows_hold_evaluation_inputs(two_tasks):
    data = DemoTorchDataset(two_tasks, context_frames=3, with_subgoals=True, val_fraction=0)
    assert len(data) == 3 * 2 + 2 * 2  # the training steps of both tasks
    assert {data[i]["task"] for i in range(len(data))} == {"corner", "half"}
    i = data.samples.index((0, 1, 2))  # corner, episode 1, step 2
    sample, episode = data[i], two_tasks[0].episode(1)
    obs = demo_observation(episode, 2, 3)
    assert sample["instruction"] == "corner step 2" and sample["step"] == 2
    assert sample["rgb"].shape == (3, H, W) and sample["rgb"].dtype == torch.uint8
    assert np.array_equal(sample["rgb"].permute(1, 2, 0).numpy(), obs.rgb)
    # slots padded at the oldest end; the held-out step 1 is context like any other
    assert sample["context_valid"].tolist() == [False, True, True]
    assert sample["context_instructions"] == ["", "corner step 0", "corner step 1"]
    assert not sample["context_rgb"][0].any()
    for slot, k in ((1, 0), (2, 1)):
        assert np.array_equal(sample["context_rgb"][slot].permute(1, 2, 0).numpy(),
                              episode.steps[k].rgb)
        assert np.array_equal(sample["context_depth"][slot].numpy(), episode.steps[k].depth)
    # subgoals: the depth after each step, the last one the final frame
    assert np.array_equal(sample["subgoal"].numpy(), episode.final_depth)
    assert sample["subgoals_valid"].tolist() == [True, True, True]
    half = data[data.samples.index((1, 0, 0))]
    assert half["subgoals_valid"].tolist() == [True, True, False]  # padded to 3 steps
    assert half["context_valid"].tolist() == [False, False, False]
    assert half["pick_px"].tolist() == [[0.0, 0.0], list(MARK)]  # left arm idle
    assert half["arm_active"].tolist() == [False, True]
    batch = next(iter(torch.utils.data.DataLoader(data, batch_size=4)))
    assert batch["context_rgb"].shape == (4, 3, 3, H, W)


def test_a_label_after_a_known_rotation_moves_with_the_images(two_tasks):
    data = DemoTorchDataset(two_tasks[0], context_frames=2, augment=True, val_fraction=0)
    # 90 degrees counter-clockwise about the centre (16, 16): (+4.5, +0.5) -> (+0.5, -4.5)
    sample = data.sample(data.samples.index((0, 0, 2)), (90.0, (0.0, 0.0)))
    np.testing.assert_allclose(sample["pick_px"].numpy(), [[0, 0], [16.5, 11.5]], atol=1e-5)
    for mask in (sample["mask"], *sample["context_mask"]):  # the frame and its context
        assert np.argwhere(mask.numpy()).tolist() == [[11, 16]]  # (row, column)
    assert sample["depth"][11, 16] < 0.6
    shifted = data.sample(0, (0.0, (3.0, -2.0)))
    np.testing.assert_allclose(shifted["place_px"][1].numpy(), [11.5, 6.5], atol=1e-5)


def test_augmentation_is_seeded_by_epoch_and_index(two_tasks):
    data = DemoTorchDataset(two_tasks, context_frames=1, augment=True, seed=3, val_fraction=0)
    draws = [data.transform(i) for i in range(len(data))]
    assert all(abs(a) <= 5 and max(map(abs, s)) <= 5 for a, s in draws)
    first = data[2]
    assert data.transform(2) == draws[2]
    assert torch.equal(first["rgb"], data[2]["rgb"])
    np.testing.assert_allclose(first["pick_px"][1].numpy(), data.sample(2, draws[2])[
        "pick_px"][1].numpy())
    data.set_epoch(1)
    assert data.transform(2) != draws[2]
    assert DemoTorchDataset(two_tasks, 1, augment=False).transform(0) is None


def test_validation_split_is_by_episode_and_deterministic(tmp_path):
    ds = _dataset(tmp_path / "d", "corner", 10, [True, False, True])
    train = DemoTorchDataset(ds, context_frames=3, seed=5, val_fraction=0.2)
    val = DemoTorchDataset(ds, context_frames=3, seed=5, split="val", val_fraction=0.2)
    assert len(val.episodes) == 2 and len(train.episodes) == 8
    assert not set(train.episodes) & set(val.episodes)
    assert sorted(train.episodes + val.episodes) == [(0, e) for e in range(10)]
    assert len(train) + len(val) == 20
    again = DemoTorchDataset(ds, context_frames=3, seed=5, split="val", val_fraction=0.2)
    assert again.samples == val.samples
    others = {validation_episodes([(0, e) for e in range(10)], 0.2, s) for s in range(6)}
    assert len(others) > 1  # the seed chooses
    assert len(validation_episodes([(0, 0), (0, 1)], 0.1, 0)) == 1  # at least one...
    assert validation_episodes([(0, 0)], 0.1, 0) == frozenset()  # ...never all


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"split": "test"}, "unknown split 'test'; valid splits: train, val"),
    ({"context_frames": -1}, "context_frames must be >= 0, got -1"),
    ({"val_fraction": 1.0}, r"val_fraction must be in \[0, 1\), got 1.0"),
])
def test_bad_arguments_are_one_line_errors(two_tasks, kwargs, message):
    with pytest.raises(ValueError, match=message):
        DemoTorchDataset(two_tasks, **{"context_frames": 3, **kwargs})


def test_a_real_dataset_gives_the_builders_observations(shared_cache):
    from harness.demos import DemoConfig, generate_demos

    path = generate_demos(DemoConfig(task="corner", episodes=1, sim_preset="tiny",
                                     cache_dir=shared_cache, progress=False))
    data = DemoTorchDataset(DemoDataset(path), context_frames=3, with_subgoals=True,
                            val_fraction=0)
    assert [s for _, _, s in data.samples] == [0, 2, 3]  # step 1 is held out in seed 0
    last = data[2]
    assert last["context_valid"].tolist() == [True, True, True]  # step 1 included
    obs = demo_observation(DemoDataset(path).episode(0), 3, 3, subgoal_frames=True)
    assert last["context_instructions"] == [k.instruction for k in obs.context]
    assert np.array_equal(last["depth"].numpy(), obs.depth)
    assert np.array_equal(last["subgoals"].numpy(), np.stack(obs.subgoals))


def _with_left_step(path, taught: bool) -> DemoDataset:
    """Two episodes of two steps: right arm, then left arm (taught or oracle-performed)."""
    rng = np.random.default_rng(0)
    with DatasetWriter(path, {"task": "left"}, {}) as writer:
        for e in range(2):
            episode = _episode(rng, "left", e, [True, True])
            rgb, depth, mask = _frame(rng, marked=True)
            left = DemoStep.one_arm(
                "left", MARK, (8.5, 8.5), np.zeros(3), np.ones(3), instruction="left",
                subtask="l", index=1, training=taught, rgb=rgb, depth=depth, mask=mask,
                positions_before=np.zeros((4, 3)), positions_after=np.ones((4, 3)))
            writer.add_episode(replace(episode, steps=(episode.steps[0], left)))
    return DemoDataset(path)


def test_training_arms_reads_the_demonstration_steps_arms(two_tasks, tmp_path):
    """What the trainer switches on (baselines/common/learned.py `for_data`): the arms the
    *training* steps move. A left-arm step the oracle performed (not taught) does not
    count; a taught one does, and its samples carry its row."""
    assert [d.training_arms() for d in two_tasks] == [("right",), ("right",)]
    assert _with_left_step(tmp_path / "oracle", taught=False).training_arms() == ("right",)
    data = _with_left_step(tmp_path / "taught", taught=True)
    assert data.training_arms() == ("left", "right")
    samples = DemoTorchDataset(data, context_frames=0, val_fraction=0.0)
    rows = [samples.arrays(i) for i in range(len(samples))]
    assert [r["arm_active"].tolist() for r in rows] == [[False, True], [True, False]] * 2
    assert rows[1]["pick_px"][0].tolist() == list(MARK) and rows[1]["pick_px"][1].sum() == 0
