"""Advisory file locks: one writer per result directory or dataset at a time.

Two runs writing one `--out` would both run every episode and append twice; two
`harness demos` writing one dataset would race for its final name. Each takes an
exclusive `fcntl.flock` on a lock file and writes its pid there, so a refused run can
name the holder. The kernel drops a flock when its process dies, so a lock left by a
killed run never blocks the next one (the stale pid in the file is just overwritten).

Locks are re-entrant within one process (`harness run` holds its `--out` while the
evaluation it calls takes the same lock).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path

_HELD: dict[str, tuple[int, int]] = {}  # resolved path -> (fd, depth)


class LockHeld(ValueError):
    """Another live process holds the lock (one-line message naming its pid)."""


def holder_pid(path: Path) -> str:
    """The pid written into the lock file by its holder ("unknown" if unreadable)."""
    try:
        text = path.read_text(encoding="ascii", errors="replace").strip()
    except OSError:
        return "unknown"
    return text if text.isdigit() else "unknown"


def _try_lock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


@contextlib.contextmanager
def exclusive_lock(path: Path, what: str, *, wait: bool = False,
                   poll_s: float = 0.2) -> Iterator[None]:
    """Hold an exclusive lock on `path` (created if needed) for the `with` block.

    `what` names the locked thing in messages. Without `wait`, a lock held by another
    process raises LockHeld; with it, one line goes to stderr and the call waits.
    """
    key = str(path.resolve())
    if key in _HELD:
        fd, depth = _HELD[key]
        _HELD[key] = (fd, depth + 1)
        try:
            yield
        finally:
            fd, depth = _HELD[key]
            _HELD[key] = (fd, depth - 1)
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        if not _try_lock(fd):
            if not wait:
                raise LockHeld(f"{what} is in use by another harness process (pid "
                               f"{holder_pid(path)}); wait for it to finish or choose "
                               "another --out")
            print(f"harness: waiting for pid {holder_pid(path)}, which is writing {what}",
                  file=sys.stderr)
            while not _try_lock(fd):
                time.sleep(poll_s)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        _HELD[key] = (fd, 1)
        try:
            yield
        finally:
            del _HELD[key]
    finally:
        os.close(fd)  # closing the descriptor releases the flock
