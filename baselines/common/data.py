"""Demonstrations as a torch `Dataset`: one sample per training step, evaluation's inputs.

Every sample is built through `harness.protocol.demo_observations.demo_observation`, the function
that gives the exact `Observation` evaluation gives at that step (docs/architecture.md, "The
data path"), so context and subgoal windows hold what a policy will see: the previous
keyframes, oracle steps included, and the depth after each step.

* Multi-task mixing: the samples are the union of the training steps of every dataset
  given (a `--task all` dataset already holds all five tasks; a list of datasets works
  too); a sampler or `shuffle=True` mixes them.
* Windows: `context_frames` slots, padded at the oldest end, so the most recent keyframe is
  always the last slot; `context_valid` marks the filled ones (an attention mask). With
  `with_subgoals`, `subgoal` is the depth after this step and `subgoals` the whole
  episode's, padded to the longest episode with `subgoals_valid`.
* Augmentation (`augment=True`): one rotation (up to +-5 degrees) and shift (up to +-5 px)
  per sample, drawn from (seed, epoch, index), applied to the frame, the context and
  subgoal frames and the pick/place labels together (baselines/common/augment.py). A draw
  that would move an acting arm's label off the image is redrawn (8 tries, then none).
* Images: `with_rgb=False` leaves out the RGB frames (and their resampling) for a
  method that reads depth only.
* Views: a method's `SampleView` builds its inputs from `arrays_at` (numpy, subgoals
  unpadded) and converts once with `tensors`.
* Validation: whole episodes, chosen from `seed` alone (`split="val"`, `val_fraction`), so
  no step of a validation episode is trained on and the split is the same in every run.

Sample (a dict; H, W the image size, C = context_frames, G = the longest episode):
    rgb (3,H,W) uint8, depth (H,W) float32, mask (H,W) bool          the current frame
    context_rgb (C,3,H,W) uint8, context_depth (C,H,W) float32, context_mask (C,H,W)
        bool, context_valid (C,) bool, context_instructions (list of C str, "" if empty)
    subgoal (H,W), subgoals (G,H,W) float32, subgoals_valid (G,) bool  (with_subgoals)
    pick_px, place_px (2,2) float32 per arm ("left", "right"), arm_active (2,) bool:
        labels in the (u, v) pixel convention of baselines/common/heatmaps.py; an idle
        arm's row is zeros
    instruction, task (str), dataset, episode, step (int)

It imports the builder and the public types only, never the simulator or the protocol
(`harness.camera` holds the camera; tests/baselines/common/test_imports.py keeps it so).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch.utils.data import Dataset

from baselines.common.augment import draw_transform, transform_images, transform_points
from harness.camera import Camera
from harness.data import DemoDataset, DemoEpisode
from harness.protocol.demo_observations import demo_observation

if TYPE_CHECKING:
    from harness.types import Keyframe, Observation

__all__ = ["SPLITS", "DemoTorchDataset", "context_window", "split_views", "validation_episodes"]

SPLITS = ("train", "val")
_REDRAWS = 8
_CACHED_EPISODES = 8  # decoded episodes kept per dataset object (and per loader worker)

Transform = tuple[float, tuple[float, float]]  # (angle_deg, (du, dv))


def context_window(context: Sequence[Keyframe], slots: int
                   ) -> tuple[list[Keyframe | None], np.ndarray]:
    """The `slots` context slots of an observation: its last `slots` keyframes, padded
    with None at the oldest end, so the most recent keyframe is always the last slot; and
    (slots,) bool, the filled ones. Training samples and acting (baselines/bifold/
    inputs.py) lay the window out here alike."""
    frames = list(context)[-slots:] if slots else []
    pad = slots - len(frames)
    return [None] * pad + frames, np.arange(slots) >= pad


def validation_episodes(episode_keys: Sequence[tuple[int, int]], val_fraction: float,
                        seed: int) -> frozenset[tuple[int, int]]:
    """The (dataset, episode) keys held out for validation: `round(val_fraction * n)` of
    the n keys (at least one when the fraction is positive and n >= 2), drawn from
    `seed` only."""
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
    keys = sorted(episode_keys)
    count = round(val_fraction * len(keys))
    if val_fraction > 0 and len(keys) >= 2:
        count = min(max(count, 1), len(keys) - 1)
    order = np.random.default_rng(seed).permutation(len(keys))
    return frozenset(keys[i] for i in order[:count])


class DemoTorchDataset(Dataset):
    """The training steps of one or more `DemoDataset`s as tensors (module docstring)."""

    def __init__(self, datasets: DemoDataset | Sequence[DemoDataset], context_frames: int,
                 with_subgoals: bool = False, augment: bool = False, seed: int = 0,
                 split: str = "train", val_fraction: float = 0.1, *,
                 max_rotation_deg: float = 5.0, max_shift_px: float = 5.0,
                 with_rgb: bool = True) -> None:
        self.datasets = [datasets] if isinstance(datasets, DemoDataset) else list(datasets)
        if not self.datasets:
            raise ValueError("DemoTorchDataset needs at least one DemoDataset")
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(SPLITS)}")
        if context_frames < 0:
            raise ValueError(f"context_frames must be >= 0, got {context_frames}")
        self.context_frames = context_frames
        self.with_subgoals = with_subgoals
        self.with_rgb = with_rgb
        self.augment = augment
        self.seed = seed
        self.split = split
        self.max_rotation_deg = max_rotation_deg
        self.max_shift_px = max_shift_px
        self.epoch = 0
        taught = sorted({(d, e) for d, ds in enumerate(self.datasets)
                         for e, _ in ds.training_steps})
        held_out = validation_episodes(taught, val_fraction, seed)
        self.samples: list[tuple[int, int, int]] = [
            (d, e, s) for d, ds in enumerate(self.datasets) for e, s in ds.training_steps
            if ((d, e) in held_out) == (split == "val")]
        self.max_steps = max(max(ds.episode_steps, default=0) for ds in self.datasets)
        self._episodes: OrderedDict[tuple[int, int], DemoEpisode] = OrderedDict()
        self._cameras: dict[tuple[int, int], Camera] = {}

    def __len__(self) -> int:
        return len(self.samples)

    def set_epoch(self, epoch: int) -> None:
        """Augmentation draws depend on the epoch: call before each epoch's iteration
        (loader workers copy the dataset when an iterator starts)."""
        self.epoch = int(epoch)

    @property
    def episodes(self) -> list[tuple[int, int]]:
        """The (dataset, episode) keys of this split."""
        return sorted({(d, e) for d, e, _ in self.samples})

    def episode(self, dataset: int, index: int) -> DemoEpisode:
        """A decoded episode, from a small cache (samples of one episode share it)."""
        key = (dataset, index)
        if key in self._episodes:
            self._episodes.move_to_end(key)
        else:
            self._episodes[key] = self.datasets[dataset].episode(index)
            if len(self._episodes) > _CACHED_EPISODES:
                self._episodes.popitem(last=False)
        return self._episodes[key]

    def observation(self, index: int) -> Observation:
        """The observation evaluation gives at sample `index`'s step."""
        d, e, s = self.samples[index]
        return demo_observation(self.episode(d, e), s, self.context_frames,
                                subgoal_frames=self.with_subgoals)

    def transform(self, index: int) -> Transform | None:
        """The augmentation of sample `index` this epoch (None without augmentation, or
        when every draw would move an acting arm's label off the image)."""
        if not self.augment:
            return None
        d, e, s = self.samples[index]
        step = self.episode(d, e).steps[s]
        h, w = step.image_shape
        labels = np.concatenate([step.arm_pick_px[step.arm_active],
                                 step.arm_place_px[step.arm_active]])
        rng = np.random.default_rng([self.seed, self.epoch, index])
        for _ in range(_REDRAWS):
            angle, shift = draw_transform(rng, self.max_rotation_deg, self.max_shift_px)
            moved = transform_points(labels, angle, shift, h, w)
            if np.all((moved >= 0) & (moved < [w, h])):
                return angle, shift
        return None

    def camera(self, dataset: int, episode: int) -> Camera:
        """The camera of an episode, built once from its stored parameters."""
        key = (dataset, episode)
        if key not in self._cameras:
            self._cameras[key] = Camera(**self.episode(dataset, episode).camera)
        return self._cameras[key]

    def __getitem__(self, index: int) -> dict[str, Any]:
        return self.tensors(self.arrays_at(index))

    def arrays_at(self, index: int) -> dict[str, Any]:
        """Sample `index` under this epoch's draw, as numpy arrays (`arrays`)."""
        if not -len(self) <= index < len(self):
            raise IndexError(f"sample {index} out of range for {len(self)} samples")
        index %= len(self)
        return self.arrays(index, self.transform(index))

    def sample(self, index: int, transform: Transform | None = None) -> dict[str, Any]:
        """Sample `index` under `transform` ((angle_deg, (du, dv)) or None) as tensors: the
        path `__getitem__` takes with the epoch's draw, open to a known transform."""
        return self.tensors(self.arrays(index, transform))

    def arrays(self, index: int, transform: Transform | None = None) -> dict[str, Any]:
        """Sample `index` under `transform` with numpy arrays where the tensors go, and
        `subgoals` the episode's G frames unpadded: what a method's view builds its own
        inputs from before `tensors` (which pads the subgoals to the longest episode)."""
        d, e, s = self.samples[index]
        episode = self.episode(d, e)
        step = episode.steps[s]
        obs = self.observation(index)
        h, w = step.image_shape
        window, valid = context_window(obs.context, self.context_frames)
        blank_rgb, blank = np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.float32)
        blank_mask = np.zeros((h, w), bool)
        groups = {  # every image of the sample, by key, in one list for one transform
            "rgb": [obs.rgb] if self.with_rgb else [],
            "depth": [obs.depth], "mask": [obs.mask],
            "context_rgb": ([blank_rgb if k is None else k.rgb for k in window]
                            if self.with_rgb else []),
            "context_depth": [blank if k is None else k.depth for k in window],
            "context_mask": [blank_mask if k is None else k.mask for k in window],
            "subgoals": list(obs.subgoals) if self.with_subgoals else [],
        }
        images = [image for group in groups.values() for image in group]
        pick, place = step.arm_pick_px.copy(), step.arm_place_px.copy()
        if transform is not None:
            angle, shift = transform
            images = list(transform_images(images, angle, shift))
            active = step.arm_active
            pick[active] = transform_points(pick[active], angle, shift, h, w)
            place[active] = transform_points(place[active], angle, shift, h, w)
        else:  # copies: a caller may write into the arrays, never into the cached episode
            images = [np.array(x) for x in images]
        moved = iter(images)
        out: dict[str, Any] = {key: [next(moved) for _ in group] for key, group in groups.items()}
        if not self.with_rgb:
            del out["rgb"], out["context_rgb"]
        for key in ("rgb", "depth", "mask"):
            if key in out:
                (out[key],) = out[key]  # one frame, not a list
        goals = out.pop("subgoals")
        out |= {
            "context_valid": valid,
            "context_instructions": ["" if k is None else k.instruction for k in window],
            "pick_px": pick, "place_px": place, "arm_active": step.arm_active.copy(),
            "instruction": obs.instruction, "task": obs.task,
            "dataset": d, "episode": e, "step": s,
        }
        if self.with_subgoals:
            out["subgoal"] = np.array(goals[s])
            out["subgoals"] = goals
        return out

    def tensors(self, arrays: dict[str, Any]) -> dict[str, Any]:
        """A sample of `arrays` as the tensors of the module docstring (fixed sizes, so
        the default collation stacks them)."""
        h, w = arrays["depth"].shape
        out = dict(arrays)
        if "rgb" in arrays:
            out["rgb"] = _chw(arrays["rgb"])
            out["context_rgb"] = _stack([_chw(x) for x in arrays["context_rgb"]],
                                        (0, 3, h, w), torch.uint8)
        out["depth"] = torch.from_numpy(arrays["depth"])
        out["mask"] = torch.from_numpy(arrays["mask"])
        out["context_depth"] = _stack([torch.from_numpy(x) for x in arrays["context_depth"]],
                                      (0, h, w), torch.float32)
        out["context_mask"] = _stack([torch.from_numpy(x) for x in arrays["context_mask"]],
                                     (0, h, w), torch.bool)
        for key in ("context_valid", "pick_px", "place_px", "arm_active"):
            out[key] = torch.from_numpy(arrays[key])
        if self.with_subgoals:
            goals = arrays["subgoals"]
            stacked = np.zeros((self.max_steps, h, w), np.float32)
            stacked[:len(goals)] = np.stack(goals)
            out["subgoal"] = torch.from_numpy(arrays["subgoal"])
            out["subgoals"] = torch.from_numpy(stacked)
            out["subgoals_valid"] = torch.arange(self.max_steps) < len(goals)
        return out


class SampleView(Dataset):
    """A method's view of a DemoTorchDataset: the shared samples, turned by the subclass's
    `__getitem__` into what its network reads (a `Learner.samples`, baselines/common/
    learner.py). Deng, CLIPort and Foldsformer wrap the same dataset the same way; only
    the per-sample conversion differs."""

    def __init__(self, base: DemoTorchDataset) -> None:
        self.base = base

    def __len__(self) -> int:
        return len(self.base)

    def set_epoch(self, epoch: int) -> None:
        self.base.set_epoch(epoch)

    def camera(self, index: int) -> Camera:
        """The camera of sample `index`'s episode (indices wrap, as the base's do)."""
        d, e, _ = self.base.samples[index % len(self)]
        return self.base.camera(d, e)


def split_views(dataset: Any, view: Any, *, augment: bool, val_fraction: float, seed: int,
                context_frames: int = 0, **options: Any) -> tuple[Any, Any]:
    """(train, validation) `view`s of `dataset`, split by episode, the shared augmentation
    on train only; `options` go to both DemoTorchDatasets (e.g. with_subgoals)."""
    common = dict(context_frames=context_frames, seed=seed, val_fraction=val_fraction,
                  **options)
    return (view(DemoTorchDataset(dataset, augment=augment, split="train", **common)),
            view(DemoTorchDataset(dataset, augment=False, split="val", **common)))


def _chw(rgb: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1)))


def _stack(tensors: list[torch.Tensor], empty: tuple[int, ...],
           dtype: torch.dtype) -> torch.Tensor:
    return torch.stack(tensors) if tensors else torch.zeros(empty, dtype=dtype)

