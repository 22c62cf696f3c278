"""Stretches of code that an interrupt must not cut in two.

Ctrl-C and SIGTERM raise where the main thread happens to be (harness/interrupts.py). Two
places cannot take that: starting a child process (the child would read half of its
start-up message and print an EOFError traceback from inside multiprocessing), and a
zarr write, which runs on zarr's own event-loop thread and goes on writing into a
partial dataset after the exception has left, so that the partial directory removed by
the cleanup is made again. Inside `held()` the signal handler keeps the signal
(`hold_signal`); it is sent again when the outermost `held()` ends, and then raises.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

_depth: list[bool] = []  # one entry per `held()` open (they nest)
_kept: list[int] = []  # signals that arrived meanwhile


@contextlib.contextmanager
def held() -> Iterator[None]:
    _depth.append(True)
    try:
        yield
    finally:
        _depth.pop()
        if not _depth and _kept:
            signum = _kept[0]
            _kept.clear()
            os.kill(os.getpid(), signum)


def hold_signal(signum: int) -> bool:
    """For a signal handler: keep `signum` for later and return True inside `held()`;
    False outside (the handler raises at once)."""
    if not _depth:
        return False
    _kept.append(signum)
    return True
