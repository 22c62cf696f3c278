"""Datasets cached by their generation parameters.

The directory of a dataset is `<cache_root>/<task>-<digest>`, the digest being the first
16 hex digits of the SHA-256 of the parameters' canonical JSON: the same parameters always
find the same dataset, and changing any parameter (seed, episodes, sim preset, camera...)
makes a new one instead of silently reusing stale data. The stored parameters are checked
again on opening, which catches a hand-edited or colliding directory.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from harness.data.reader import DemoDataset
from harness.util.jsonvalues import parameters_digest

DIGEST_CHARS = 16


def dataset_path_for(cache_root: str | os.PathLike, parameters: Mapping[str, Any]) -> Path:
    """Where the dataset generated with `parameters` lives (or will live) under `cache_root`."""
    task = str(parameters.get("task", "demos"))
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", task).strip("._") or "demos"
    return Path(cache_root) / f"{safe}-{parameters_digest(parameters)[:DIGEST_CHARS]}"


def find_or_none(cache_root: str | os.PathLike,
                 parameters: Mapping[str, Any]) -> DemoDataset | None:
    """The cached dataset for `parameters`, or None when there is none yet.

    A directory that exists but is corrupt, of another format, or stores other parameters
    is a DatasetError, not None: regenerating over it silently could hide a real problem
    (delete the directory to regenerate).
    """
    path = dataset_path_for(cache_root, parameters)
    if not path.exists():
        return None
    return DemoDataset(path, expected_parameters=parameters)
