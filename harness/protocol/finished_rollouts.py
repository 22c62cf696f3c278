"""Finished rollouts of a dataset being generated, kept on disk until it is written.

A 500-demonstration dataset takes hours of oracle rollouts on a laptop, and the dataset
itself is written in one go (harness/data/writer.py: a partial directory renamed at the
end, so that a reader never sees half a dataset). Without this store a killed `harness
demos` lost every rollout it had finished. Each finished rollout is pickled here as it
arrives, under the dataset's parameter digest and the rollout's index; the next run with
the same parameters loads them and rolls out only the rest. A rollout is a pure function
of its spec (same seed, same bits), so the dataset's bytes do not depend on how many runs
made it. The store is removed once the dataset is written.

Pickle, not npz: a `RolloutResult` is a tree of dataclasses with frames, which is what the
worker processes already send through pipes; the files live in the user's own cache. A
file that does not load is recomputed, never trusted.
"""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

from harness.protocol.episodes import RolloutResult
from harness.util.atomic_files import atomic_write


class FinishedRollouts:
    """The rollouts finished so far for one set of generation parameters."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory

    def _path(self, index: int) -> Path:
        return self.directory / f"{index:06d}.pkl"

    def load(self, count: int) -> dict[int, RolloutResult]:
        """The stored rollouts among indices 0..count-1; damaged files are dropped."""
        found: dict[int, RolloutResult] = {}
        for index in range(count):
            path = self._path(index)
            if not path.exists():
                continue
            try:
                with path.open("rb") as handle:
                    result = pickle.load(handle)
            except Exception:  # damaged or from another code version: roll out again
                path.unlink(missing_ok=True)
                continue
            if isinstance(result, RolloutResult):
                found[index] = result
        return found

    def save(self, index: int, result: RolloutResult) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        with atomic_write(self._path(index)) as handle:
            pickle.dump(result, handle, protocol=pickle.HIGHEST_PROTOCOL)

    def remove(self) -> None:
        shutil.rmtree(self.directory, ignore_errors=True)
