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
from harness.data.episode import STEP_ARRAYS, DemoEpisode, DemoStep
from harness.data.errors import DatasetError
from harness.data.manifest import manifest_problem
from harness.data.schema import (
    EPISODE_ATTRS,
    EPISODES_GROUP,
    FORMAT,
    FORMAT_VERSION,
    episode_key,
)
from harness.jsonvalues import differing_keys, jsonable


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
        self._attrs = attrs
        steps = attrs.get("episode_steps")
        if (not isinstance(steps, list) or attrs.get("num_episodes") != len(steps)
                or not all(isinstance(s, int) and s > 0 for s in steps)):
            raise DatasetError(f"{self.path} is corrupt: bad episode index in root attributes")
        self._episode_steps: list[int] = steps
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
        """Number of steps of each episode."""
        return tuple(self._episode_steps)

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
            texts = attrs["instructions"], attrs["step_subtasks"]
            if any(not isinstance(t, list) or len(t) != num_steps for t in texts):
                raise DatasetError(f"{where}: instructions / step_subtasks do not match "
                                   f"its {num_steps} steps")
            steps = tuple(
                DemoStep(instruction=attrs["instructions"][s], subtask=attrs["step_subtasks"][s],
                         **{name: arr[s] for name, arr in arrays.items()})
                for s in range(num_steps))
            return DemoEpisode(task=attrs["task"], subtask=attrs["subtask"],
                               split=attrs["split"], seed=attrs["seed"], cloth=attrs["cloth"],
                               camera=attrs["camera"], steps=steps)
        except DatasetError:
            raise
        except zarr_store.STORE_ERRORS as e:
            raise DatasetError(f"{where}: {_one_line(e)}") from e

    def episodes(self) -> Iterator[DemoEpisode]:
        for i in range(len(self)):
            yield self.episode(i)

    def steps(self) -> Iterator[tuple[int, int, DemoStep]]:
        """Every step, flat: (episode index, step index, step), in dataset order."""
        for i, episode in enumerate(self.episodes()):
            for j, step in enumerate(episode.steps):
                yield i, j, step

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
