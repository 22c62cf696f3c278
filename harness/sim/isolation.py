"""Run simulations in fresh, clean processes: the way to bitwise-reproducible episodes.

Why: PyBullet is bitwise deterministic across fresh processes, but a second episode in a
process that already simulated one differs by about a centimetre, even after
`resetSimulation` or reconnecting (docs/simulator.md: state survives inside the engine). So every
episode gets a process of its own.

How: a multiprocessing *forkserver* whose server imports numpy, pybullet and this package
but never connects to a physics server. Each child is forked from that pristine server, so
it starts in milliseconds with the imports done and no engine state. `fn` and its
arguments must be picklable (a module-level function); its result comes back by pickle,
and an exception it raises is re-raised in the caller with its type (SimulationDiverged
keeps cause and detail).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import traceback
from collections.abc import Callable, Iterable, Iterator
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

_PRELOAD = ["numpy", "harness.sim.quiet_pybullet", "harness.sim.pybullet_backend"]
_CONTEXT: mp.context.BaseContext | None = None


class IsolatedProcessDied(RuntimeError):
    """The child process ended without returning (a crash inside the engine, a kill)."""


def _context() -> mp.context.BaseContext:
    """The forkserver context (spawn where fork is unavailable), created once."""
    global _CONTEXT
    if _CONTEXT is None:
        if "forkserver" in mp.get_all_start_methods():
            ctx = mp.get_context("forkserver")
            ctx.set_forkserver_preload(_PRELOAD)
        else:  # pragma: no cover - Windows / exotic platforms
            ctx = mp.get_context("spawn")
        _CONTEXT = ctx
    return _CONTEXT


def _child(conn: Connection, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
    try:
        result = fn(*args, **kwargs)
        payload: tuple = ("ok", result)
    except BaseException as exc:  # the caller re-raises it
        payload = ("error", exc, traceback.format_exc())
    try:
        conn.send(payload)
    except Exception as exc:  # result or exception not picklable
        conn.send(("error", RuntimeError(f"isolated call's outcome could not be sent back: "
                                         f"{exc!r}"), traceback.format_exc()))
    finally:
        conn.close()


class _Job:
    """One child process and the pipe its single outcome comes back on."""

    def __init__(self, index: int, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
        ctx = _context()
        self.index = index
        self.reader, writer = ctx.Pipe(duplex=False)
        self.process = ctx.Process(target=_child, args=(writer, fn, args, kwargs),
                                   name=f"fold-harness-isolated-{index}")
        self.process.start()
        writer.close()

    def outcome(self) -> Any:
        try:
            payload = self.reader.recv()
        except EOFError:
            payload = None
        finally:
            self.reader.close()
        self.process.join()
        if payload is None:
            raise IsolatedProcessDied(
                f"isolated process {self.index} exited with code {self.process.exitcode} "
                "without a result")
        if payload[0] == "ok":
            return payload[1]
        exc = payload[1]
        if hasattr(exc, "add_note"):  # Python >= 3.11: keep the child's traceback
            exc.add_note(f"raised in an isolated process:\n{payload[2]}")
        raise exc

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.reader.close()


def run_isolated(fn: Callable[..., R], *args: Any, **kwargs: Any) -> R:
    """`fn(*args, **kwargs)` in a fresh process; its result, or its exception re-raised."""
    return _Job(0, fn, args, kwargs).outcome()


def isolated_map(fn: Callable[[T], R], items: Iterable[T],
                 workers: int | None = None) -> Iterator[tuple[int, R]]:
    """Yield `(index, fn(item))` as they complete, one fresh process per item.

    At most `workers` processes run at once (None or < 1: the number of CPUs). An exception
    in any item is re-raised here when its turn comes, and the other children are stopped.
    """
    todo = list(enumerate(items))
    limit = workers if workers is not None and workers >= 1 else (os.cpu_count() or 1)
    todo.reverse()
    running: dict[Connection, _Job] = {}
    try:
        while todo or running:
            while todo and len(running) < limit:
                i, item = todo.pop()
                job = _Job(i, fn, (item,), {})
                running[job.reader] = job
            for reader in wait(list(running)):
                job = running.pop(reader)  # type: ignore[arg-type]
                yield job.index, job.outcome()
    finally:
        for job in running.values():
            job.kill()
