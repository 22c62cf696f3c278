"""Checking, before any work, that a directory the harness will write to can be written.

A run that finds out after an hour of simulation that its `--out` is a file, or that the
cache sits on a read-only disk, has wasted the hour and ends in a traceback. The check
creates the directory and a probe file in it, which is the only test that tells the truth
(permission bits and `os.access` say nothing for root, or for read-only mounts).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


class PathError(ValueError):
    """A path the harness must write is unusable (one-line message naming it)."""


def writable_directory(path: Path, what: str) -> Path:
    """`path`, created if needed, after proving a file can be written in it.

    `what` names the role in messages, e.g. "--out" or "the cache".
    """
    if path.exists() and not path.is_dir():
        raise PathError(f"{what} {path} is a file, not a directory")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise PathError(f"{what} {path} is under {parent}, which is a file")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".write-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise PathError(f"{what} {path} is not writable ({err.strerror or err})") from err
    return path
