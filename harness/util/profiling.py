"""Opt-in profiles of the harness's child processes, for benchmarks/profile_split.py.

Episode servers, demonstration rollouts and oracle references run in child processes
(harness/sim/isolation.py), where a profiler of the parent never looks. With
`FOLD_HARNESS_PROFILE_DIR` set, each child runs under `cProfile` and writes its stats
there when its work ends (a multiprocessing child leaves through `os._exit`, so no atexit
hook would run). Unset, as always outside that benchmark, this costs one lookup.
"""

from __future__ import annotations

import cProfile
import marshal
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from harness.util.atomic_files import atomic_write
from harness.util.held_signals import held

PROFILE_ENV = "FOLD_HARNESS_PROFILE_DIR"


@contextmanager
def child_profile(role: str) -> Iterator[None]:
    """Profile the block into `$FOLD_HARNESS_PROFILE_DIR/<role>-<pid>.prof` when set."""
    directory = os.environ.get(PROFILE_ENV)
    if not directory:
        yield
        return
    profile = cProfile.Profile()
    profile.enable()
    try:
        yield
    finally:
        profile.disable()
        # the parent closes a server's pipe once its result is in, and the child then
        # stops itself with SIGTERM (harness/sim/isolation.py): it waits for the stats
        with held(), atomic_write(Path(directory) / f"{role}-{os.getpid()}.prof") as out:
            profile.create_stats()  # what Profile.dump_stats writes, written atomically
            marshal.dump(profile.stats, out)  # type: ignore[attr-defined]
