"""Write a demonstration dataset so that it appears at its path whole or not at all.

Episodes go into a hidden sibling directory (`.NAME.partial-PID-TOKEN`) and the finished
store is renamed into place when the writer closes without an error. A process that
crashes or raises part-way leaves at most such a partial directory, never a half dataset
at `path` that a later run would mistake for a cached one. (The rename is atomic on one
filesystem; nothing is fsynced, so a power cut during the write is not covered.)

The root attributes, which are what makes a directory a dataset for the reader, are
written last, with a checksum of every file (`harness.data.manifest`).

A live writer holds an flock on a file inside its partial directory; a killed one leaves
the directory behind with the lock released. Opening a writer removes such stale partial
directories beside it, and never one whose writer is alive.
"""

from __future__ import annotations

import fcntl
import os
import re
import shutil
import time
import uuid
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from harness.data import zarr_store
from harness.data.episode import FINAL_ARRAYS, STEP_ARRAYS, DemoEpisode
from harness.data.manifest import WRITER_LOCK, build_manifest
from harness.data.schema import EPISODES_GROUP, FORMAT, FORMAT_VERSION, episode_key
from harness.util.held_signals import held
from harness.util.jsonvalues import jsonable

# Images are chunked one step per chunk (a reader of one step decodes one frame); the
# small per-step arrays are one chunk per episode.
_PER_STEP_CHUNKS = ("rgb", "depth", "mask")
_LEFTOVER = re.compile(r"^\..+\.(partial-\d+-[0-9a-f]{8}|old-[0-9a-f]{8})$")
_UNLOCKED_GRACE_S = 60.0  # a partial directory younger than this may not hold its lock yet


def _is_stale(directory: Path) -> bool:
    """True when no live writer holds `directory` (a partial or old leftover)."""
    if ".old-" in directory.name:
        return True  # renamed away by a finished overwrite; nobody reads it
    try:
        fd = os.open(directory / WRITER_LOCK, os.O_RDWR)
    except FileNotFoundError:  # a writer between mkdir and its lock, or an older harness
        return time.time() - directory.stat().st_mtime > _UNLOCKED_GRACE_S
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    finally:
        os.close(fd)
    return True


def remove_stale_partials(parent: Path) -> list[Path]:
    """Remove the leftovers of killed writers in `parent`; returns what was removed."""
    removed = []
    try:
        candidates = [p for p in parent.iterdir() if _LEFTOVER.match(p.name) and p.is_dir()]
    except OSError:
        return removed
    for directory in sorted(candidates):
        try:
            stale = _is_stale(directory)
        except OSError:  # vanished meanwhile: its writer finished or someone removed it
            continue
        if stale:
            shutil.rmtree(directory, ignore_errors=True)
            removed.append(directory)
    return removed


class DatasetWriter:
    """Context manager that writes episodes into a new dataset at `path`.

    Usage:
        with DatasetWriter(path, parameters, versions) as writer:
            for episode in episodes:
                writer.add_episode(episode)

    `parameters` are the generation parameters (task, split, episodes, seed, sim preset,
    camera, ...) and `versions` the software versions; both must be JSON data. An existing
    `path` is an error unless `overwrite=True`.
    """

    def __init__(self, path: str | os.PathLike, parameters: Mapping[str, Any],
                 versions: Mapping[str, Any], *, overwrite: bool = False) -> None:
        self.path = Path(path)
        self.parameters = jsonable(dict(parameters), "parameters")
        self.versions = jsonable(dict(versions), "versions")
        self.overwrite = overwrite
        self._check_free()
        self._tmp: Path | None = None
        self._root: Any = None
        self._episodes: Any = None
        self._episode_steps: list[int] = []
        self._training_steps: list[list[int]] = []
        self._lock_fd: int | None = None

    # -- lifecycle -------------------------------------------------------------------

    def __enter__(self) -> DatasetWriter:
        if self._tmp is not None:
            raise RuntimeError("this DatasetWriter is already open")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.parent / f".{self.path.name}.partial-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        tmp.mkdir()
        self._tmp = tmp
        try:
            with held():  # zarr writes on a thread of its own (harness/util/held_signals.py)
                self._root = zarr_store.create_root(tmp)  # mode "w" empties the directory
                self._lock_fd = os.open(tmp / WRITER_LOCK, os.O_RDWR | os.O_CREAT, 0o666)
                fcntl.flock(self._lock_fd, fcntl.LOCK_EX)
                remove_stale_partials(self.path.parent)
                self._episodes = self._root.create_group(EPISODES_GROUP)
        except BaseException:
            self._discard()
            raise
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is not None:
            self._discard()
            return
        try:
            self._finish()
        except BaseException:
            self._discard()
            raise

    @property
    def num_episodes(self) -> int:
        return len(self._episode_steps)

    # -- writing ---------------------------------------------------------------------

    def add_episode(self, episode: DemoEpisode) -> int:
        """Append one episode; returns its index."""
        if self._episodes is None:
            raise RuntimeError("use DatasetWriter as a context manager (`with ... as w:`)")
        if not isinstance(episode, DemoEpisode):
            raise TypeError(f"add_episode takes a DemoEpisode, got {type(episode).__name__}")
        index = len(self._episode_steps)
        attrs = jsonable({
            "task": episode.task,
            "subtask": episode.subtask,
            "split": episode.split,
            "seed": int(episode.seed),
            "instructions": episode.instructions,
            "step_subtasks": episode.step_subtasks,
            "step_indices": [s.index for s in episode.steps],
            "training": [s.training for s in episode.steps],
            "cloth": dict(episode.cloth),
            "camera": dict(episode.camera),
        }, f"episode {index}")
        with held():  # zarr writes on a thread of its own (harness/util/held_signals.py)
            group = self._episodes.create_group(episode_key(index))
            group.attrs.update(attrs)
            for name in STEP_ARRAYS:
                data = np.ascontiguousarray(episode.stacked(name))
                chunks = (1, *data.shape[1:]) if name in _PER_STEP_CHUNKS else data.shape
                zarr_store.write_array(group, name, data, chunks)
            for name in FINAL_ARRAYS:
                data = np.ascontiguousarray(getattr(episode, name))
                zarr_store.write_array(group, name, data, data.shape)
        self._episode_steps.append(episode.num_steps)
        self._training_steps.append(list(episode.training_steps))
        return index

    # -- internals -------------------------------------------------------------------

    def _check_free(self) -> None:
        if self.path.exists() and not self.overwrite:
            raise FileExistsError(f"dataset path {self.path} already exists; remove it or "
                                  "pass overwrite=True")

    def _finish(self) -> None:
        with held():  # an interrupt waits for the dataset to be whole, or raises before
            self._finish_held()

    def _finish_held(self) -> None:
        assert self._tmp is not None
        manifest = build_manifest(self._tmp)
        self._root.attrs.update({
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "num_episodes": len(self._episode_steps),
            "episode_steps": list(self._episode_steps),
            "training_steps": [list(t) for t in self._training_steps],
            "parameters": self.parameters,
            "versions": self.versions,
            "files": manifest,
        })
        (self._tmp / WRITER_LOCK).unlink()
        self._check_free()  # someone may have written the same dataset meanwhile
        old = None
        if self.path.exists():
            old = self.path.parent / f".{self.path.name}.old-{uuid.uuid4().hex[:8]}"
            os.rename(self.path, old)
        os.rename(self._tmp, self.path)
        self._tmp = None
        self._root = self._episodes = None
        self._release()
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def _discard(self) -> None:
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
        self._tmp = None
        self._root = self._episodes = None
        self._release()

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None
