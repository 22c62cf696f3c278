"""Atomic file writes: a reader, or a run killed midway, never sees half a file.

Everything the harness keeps (summaries, oracle references, settled initial states) is
written to a temporary file beside its destination and renamed over it, which POSIX
makes atomic within one filesystem.

Modes: every file the harness writes gets the mode the user's umask gives any new file
(0644 under the usual 022), as `open` gives records.jsonl. The temporary files and
directories are made here rather than by `tempfile`, whose 0600 and 0700 would survive
the rename; the kernel applies the umask, so it is never read (reading it means setting
it, which races with other threads). A file that a library writes with a mode of its own
gets the umask's through `new_file_mode`.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

_ATTEMPTS = 100  # random names tried before giving up (a clash is already unlikely)


def _unique(parent: Path, prefix: str, suffix: str, make) -> Path:
    """`make(path)` on a fresh random name in `parent`; retried while the name is taken."""
    for _ in range(_ATTEMPTS):
        path = parent / f"{prefix}{secrets.token_hex(4)}{suffix}"
        try:
            make(path)
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"no free temporary name {prefix}*{suffix} in {parent}")


def new_file_mode(directory: str | Path) -> int:
    """The mode a new file gets in `directory` (0644 under the usual umask), found by making
    one: for the files of libraries that choose their own mode (safetensors: 0600)."""
    def create(candidate: Path) -> None:
        os.close(os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))

    probe = _unique(Path(directory), ".mode-probe-", "", create)
    try:
        return stat.S_IMODE(probe.stat().st_mode)
    finally:
        probe.unlink()


def temporary_directory(parent: str | Path, prefix: str) -> Path:
    """A new, empty directory `parent/prefix<random>` with the umask's mode (where
    `tempfile.mkdtemp` gives 0700); the caller renames or removes it."""
    return _unique(Path(parent), prefix, "", lambda path: os.mkdir(path, 0o777))


def fsync_file(path: str | Path) -> None:
    """Flush `path`'s contents to disk, before a rename makes them the real file."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def replace_directory(new: str | Path, target: str | Path) -> None:
    """`new` renamed to `target`; an existing `target` is first moved aside as
    `.<name>.old-*` and removed after, so a run killed between the two renames leaves the
    old directory there, never a mixture of both."""
    new, target = Path(new), Path(target)
    old = None
    if target.exists():
        old = temporary_directory(target.parent, f".{target.name}.old-")
        os.replace(target, old / target.name)
    os.replace(new, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_write(path: str | Path) -> Iterator[BinaryIO]:
    """Open a temporary binary file beside `path`; on a clean exit it replaces `path`
    (flushed and fsync'ed first), on an exception it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fds: list[int] = []

    def create(candidate: Path) -> None:
        fds.append(os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))

    tmp = _unique(path.parent, f".{path.name}.", ".tmp", create)
    try:
        with os.fdopen(fds[0], "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
