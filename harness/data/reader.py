"""Read a demonstration dataset written by `DatasetWriter`, checking what it claims to be.

Opening checks the cheap things (a zarr store, our format and version, an episode group
per counted episode, and optionally the generation parameters); each episode's arrays
are checked against its attributes when it is read. Every problem is a `DatasetError`
with a one-line message naming the path, so a user sees "corrupt" rather than a zarr
traceback. `validate()` reads everything, for a full check.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from harness.data import zarr_store
from harness.data.episode import ARMS, FINAL_ARRAYS, STEP_ARRAYS, DemoEpisode, DemoStep
from harness.data.errors import DatasetError
from harness.data.manifest import manifest_problem
from harness.data.schema import (
    EPISODE_ATTRS,
    EPISODES_GROUP,
    FORMAT,
    FORMAT_VERSION,
    episode_key,
)
from harness.util.jsonvalues import differing_keys, jsonable


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


class DemoDataset:
    """A demonstration dataset on disk: `len()` episodes, `episode(i)`, flat `steps()`.

    `expected_parameters`, when given, must equal the stored generation parameters
    (compared as canonical JSON); otherwise DatasetError names the differing keys.
    """

    def __init__(self, path: str | os.PathLike,
                 expected_parameters: Mapping[str, Any] | None = None) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            what = "does not exist" if not self.path.exists() else "is not a directory"
            raise DatasetError(f"no demo dataset at {self.path}: it {what}")
        try:
            self._root = zarr_store.open_root(self.path)
            attrs = dict(self._root.attrs)
        except zarr_store.STORE_ERRORS as e:
            raise DatasetError(f"{self.path} is not a readable zarr store: {_one_line(e)}") from e
        if attrs.get("format") != FORMAT:
            raise DatasetError(f"{self.path} is not a fold-harness demo dataset "
                               f"(format {attrs.get('format')!r}, expected {FORMAT!r})")
        version = attrs.get("format_version")
        if version != FORMAT_VERSION:
            raise DatasetError(f"{self.path} has dataset format_version {version!r}; this "
                               f"harness reads version {FORMAT_VERSION}: delete it and run "
                               "`harness demos` again to regenerate it")
        # no conversion from version 2: it dropped the non-training steps and the final
        # frame, which the context and subgoal windows need and nothing can recompute
        self._attrs = attrs
        steps = attrs.get("episode_steps")
        if (not isinstance(steps, list) or attrs.get("num_episodes") != len(steps)
                or not all(isinstance(s, int) and s > 0 for s in steps)):
            raise DatasetError(f"{self.path} is corrupt: bad episode index in root attributes")
        self._episode_steps: list[int] = steps
        training = attrs.get("training_steps")
        if (not isinstance(training, list) or len(training) != len(steps) or not all(
                isinstance(t, list) and all(isinstance(i, int) and 0 <= i < n for i in t)
                for t, n in zip(training, steps, strict=False))):
            raise DatasetError(f"{self.path} is corrupt: bad training-step index in root "
                               "attributes")
        self._training_steps: list[list[int]] = training
        manifest = attrs.get("files")
        if not isinstance(manifest, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in manifest.items()):
            raise DatasetError(f"{self.path} is corrupt: no file manifest in root attributes")
        self._manifest: dict[str, str] = manifest
        try:
            names = zarr_store.member_names(self._root[EPISODES_GROUP])
        except zarr_store.STORE_ERRORS as e:
            raise DatasetError(f"{self.path} is corrupt: no readable '{EPISODES_GROUP}' group "
                               f"({_one_line(e)})") from e
        expected_names = [episode_key(i) for i in range(len(steps))]
        if names != expected_names:
            raise DatasetError(f"{self.path} is corrupt: {len(names)} episode groups for "
                               f"{len(steps)} recorded episodes")
        if expected_parameters is not None:
            self.check_parameters(expected_parameters)

    # -- metadata --------------------------------------------------------------------

    @property
    def parameters(self) -> dict[str, Any]:
        """The generation parameters the dataset was written with."""
        return self._attrs.get("parameters", {})

    @property
    def versions(self) -> dict[str, Any]:
        return self._attrs.get("versions", {})

    @property
    def num_steps(self) -> int:
        """Total number of steps over all episodes."""
        return sum(self._episode_steps)

    @property
    def episode_steps(self) -> tuple[int, ...]:
        """Number of steps of each episode (every step of its plan)."""
        return tuple(self._episode_steps)

    @property
    def training_steps(self) -> tuple[tuple[int, int], ...]:
        """(episode index, step index) of every demonstration step, in dataset order, read
        from the root index (no episode is decoded)."""
        return tuple((e, s) for e, steps in enumerate(self._training_steps) for s in steps)

    @property
    def num_training_steps(self) -> int:
        return sum(len(t) for t in self._training_steps)

    @property
    def untaught_episodes(self) -> int:
        """Episodes without a training step (a held-out sub-task drawn for every step):
        stored, and counted toward the episode count as in Deng et al.'s data."""
        return sum(not t for t in self._training_steps)

    def __len__(self) -> int:
        return len(self._episode_steps)

    def __repr__(self) -> str:
        return f"DemoDataset({str(self.path)!r}, episodes={len(self)}, steps={self.num_steps})"

    def check_parameters(self, expected: Mapping[str, Any]) -> None:
        """DatasetError naming the keys where the stored parameters differ from `expected`."""
        keys = differing_keys(self.parameters, jsonable(dict(expected), "parameters"))
        if keys:
            raise DatasetError(f"{self.path} was generated with other parameters; differing "
                               f"keys: {', '.join(keys)}")

    # -- data ------------------------------------------------------------------------

    def episode(self, index: int) -> DemoEpisode:
        """Episode `index` (negative counts from the end), all its steps in memory."""
        n = len(self)
        if not -n <= index < n:
            raise IndexError(f"episode {index} out of range for {n} episodes")
        index %= n
        where = f"{self.path} is corrupt: episode {index}"
        self._check_files(f"{EPISODES_GROUP}/{episode_key(index)}/")
        try:
            group = self._root[f"{EPISODES_GROUP}/{episode_key(index)}"]
            attrs = dict(group.attrs)
            missing = [k for k in EPISODE_ATTRS if k not in attrs]
            if missing:
                raise DatasetError(f"{where} lacks attributes {', '.join(missing)}")
            num_steps = self._episode_steps[index]
            arrays = {}
            for name in STEP_ARRAYS:
                if name not in group:
                    raise DatasetError(f"{where} lacks array {name!r}")
                arr = np.asarray(group[name][...])
                if arr.shape[:1] != (num_steps,):
                    raise DatasetError(f"{where}: {name} has {arr.shape[0]} steps, "
                                       f"expected {num_steps}")
                arrays[name] = arr
            final = {}
            for name in FINAL_ARRAYS:
                if name not in group:
                    raise DatasetError(f"{where} lacks array {name!r}")
                final[name] = np.asarray(group[name][...])
            lists = ("instructions", "step_subtasks", "step_indices", "training")
            if any(not isinstance(attrs[k], list) or len(attrs[k]) != num_steps for k in lists):
                raise DatasetError(f"{where}: {' / '.join(lists)} do not match its "
                                   f"{num_steps} steps")
            training = [i for i, t in enumerate(attrs["training"]) if t]
            if training != self._training_steps[index]:
                raise DatasetError(f"{where}: training steps {training} differ from the root "
                                   f"index {self._training_steps[index]}")
            steps = tuple(
                DemoStep(instruction=attrs["instructions"][s], subtask=attrs["step_subtasks"][s],
                         index=attrs["step_indices"][s], training=attrs["training"][s],
                         **{name: arr[s] for name, arr in arrays.items()})
                for s in range(num_steps))
            return DemoEpisode(task=attrs["task"], subtask=attrs["subtask"],
                               split=attrs["split"], seed=attrs["seed"], cloth=attrs["cloth"],
                               camera=attrs["camera"], steps=steps, **final)
        except ValueError as e:  # a record that fails DemoStep / DemoEpisode's checks
            raise DatasetError(f"{where}: {_one_line(e)}") from e
        except DatasetError:
            raise
        except zarr_store.STORE_ERRORS as e:
            raise DatasetError(f"{where}: {_one_line(e)}") from e

    def training_arms(self) -> tuple[str, ...]:
        """The arms ("left", "right", in that order) that some demonstration step moves,
        read from each taught episode's `arm_active` alone (no frame is decoded): a
        learned method trains two arms on a dataset where the left one acts
        (baselines/common/learned.py)."""
        used = np.zeros(len(ARMS), bool)
        for index, steps in enumerate(self._training_steps):
            if not steps:
                continue
            where = f"{self.path} is corrupt: episode {index}"
            try:
                active = np.asarray(
                    self._root[f"{EPISODES_GROUP}/{episode_key(index)}"]["arm_active"][...])
            except zarr_store.STORE_ERRORS as e:
                raise DatasetError(f"{where}: {_one_line(e)}") from e
            if active.shape != (self._episode_steps[index], len(ARMS)):
                raise DatasetError(f"{where}: arm_active has shape {active.shape}")
            used |= active[steps].any(0)
        return tuple(arm for arm, on in zip(ARMS, used, strict=True) if on)

    def episodes(self) -> Iterator[DemoEpisode]:
        for i in range(len(self)):
            yield self.episode(i)

    def steps(self, include_non_training: bool = False
              ) -> Iterator[tuple[int, int, DemoStep]]:
        """The demonstration steps, flat: (episode index, step index, step), in dataset
        order; what a trainer iterates over. `include_non_training` adds the held-out steps
        the oracle performed to keep the sequence going (context, not labels)."""
        for i in range(len(self)):
            if not include_non_training and not self._training_steps[i]:
                continue  # nothing to yield: do not decode the episode
            for step in self.episode(i).steps:
                if step.training or include_non_training:
                    yield i, step.index, step

    def verify_files(self) -> None:
        """Every file present with the bytes the writer recorded, and no other file
        (DatasetError naming the first that is not). Cheaper than `validate`: no
        decoding; the cache runs it before reusing a dataset."""
        self._check_files("")

    def _check_files(self, prefix: str) -> None:
        try:
            problem = manifest_problem(self.path, self._manifest, prefix)
        except OSError as e:
            problem = _one_line(e)
        if problem is not None:
            raise DatasetError(f"{self.path} is corrupt: {problem}; delete it to regenerate it")

    def validate(self) -> None:
        """Check every file's checksum, then read every episode completely; DatasetError
        at the first problem."""
        self.verify_files()
        for _ in self.episodes():
            pass
