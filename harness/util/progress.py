"""One switch for every progress bar of a run: `--no-progress` hides them all.

The bars live in several layers (demonstrations, references, evaluation, the shared trainer
of baselines/common), and a method's `train()` has no progress argument in the public
plugin interface. An environment variable reaches all of them, episode processes included,
without changing that interface.
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

NO_PROGRESS_ENV = "FOLD_HARNESS_NO_PROGRESS"


def progress_enabled() -> bool:
    """False inside `progress_hidden()`, in this process or in one it started."""
    return os.environ.get(NO_PROGRESS_ENV, "") in ("", "0")


@contextmanager
def progress_hidden(hidden: bool = True) -> Iterator[None]:
    """Hide the bars of this process, and of the processes it starts, inside the block."""
    before = os.environ.get(NO_PROGRESS_ENV)
    if hidden:
        os.environ[NO_PROGRESS_ENV] = "1"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(NO_PROGRESS_ENV, None)
        else:
            os.environ[NO_PROGRESS_ENV] = before
