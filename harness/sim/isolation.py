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

Interrupts: a terminal's Ctrl-C reaches every process of its foreground group, children
included, but only the parent decides what an interrupt means (harness/cli.py prints one
line), so children ignore SIGINT and are stopped by their parent. A child whose parent is
gone (killed with SIGKILL, so their pipe closes) ends at once and quietly, as nobody is
left to read its result or its traceback.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import select
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from harness.util.held_signals import held, hold_signal
from harness.util.profiling import child_profile

T = TypeVar("T")
R = TypeVar("R")

_PRELOAD = ["numpy", "harness.sim.quiet_pybullet", "harness.sim.pybullet_backend"]
_STOP_GRACE_S = 2.0  # how long stopped children get to clean up before SIGKILL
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
            _start_forkserver()
        else:  # pragma: no cover - Windows / exotic platforms
            ctx = mp.get_context("spawn")
        _CONTEXT = ctx
    return _CONTEXT


def _start_forkserver() -> None:
    """Start multiprocessing's forkserver with SIGINT blocked.

    A blocked signal stays blocked across fork and exec, so the forkserver and every child
    forked from it never get a terminal's Ctrl-C, not even while the forkserver's
    interpreter starts, before any code of ours could ignore it (a Ctrl-C then printed a
    traceback from inside `import multiprocessing`). Here the signal only waits: the
    harness gets it as soon as the forkserver is started.
    """
    from multiprocessing import forkserver, resource_tracker

    # first, on its own: it blocks SIGINT to start its process but then unblocks it, which
    # would undo the block below (once it runs, the forkserver's call to it does nothing)
    resource_tracker.ensure_running()
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not POSIX
        forkserver.ensure_running()
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        forkserver.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


class ParentGone(SystemExit):
    """The parent of this child is gone, or stopped it: the child ends quietly (a
    SystemExit, so multiprocessing prints no traceback and `finally` blocks still run)."""

    def __init__(self) -> None:
        super().__init__(0)


def _parent_gone(signum: int, frame: object) -> None:
    if hold_signal(signum):  # inside held(): raised when it ends
        return
    raise ParentGone


def prepare_child(conn: Connection) -> None:
    """The first thing every child of this module does: ignore Ctrl-C (its parent handles
    it), end quietly on SIGTERM (its parent's way to stop it), and end the same way as soon
    as the parent's end of `conn` closes, that is when the parent dies, even in the middle
    of an episode (the forkserver that forked the child outlives the parent while any of
    its children runs, so the child cannot wait for its parent process to go)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _parent_gone)
    if hasattr(select, "poll"):
        # a duplicate, so that the thread never polls a number the child closed and reused
        watched = os.dup(conn.fileno())
        threading.Thread(target=_stop_when_closed, args=(watched,), daemon=True,
                         name="fold-harness-parent-watch").start()


def _stop_when_closed(fd: int) -> None:
    """Wait until the other end of the pipe or socket `fd` is closed everywhere (POLLHUP,
    or POLLERR for a pipe's write end), then SIGTERM this process: `_parent_gone` runs in
    the main thread, where its exception unwinds the episode and its `finally` blocks."""
    poller = select.poll()
    poller.register(fd, 0)  # no data events: only the hang-up and error ones, always on
    while not poller.poll():  # blocks until one of them
        pass
    os.kill(os.getpid(), signal.SIGTERM)


class ParentPipe:
    """A child's end of its pipe to the parent: a closed pipe (the parent died) is
    `ParentGone`, not an EOFError or BrokenPipeError traceback."""

    _GONE = (EOFError, BrokenPipeError, ConnectionResetError)

    def __init__(self, conn: Connection) -> None:
        self._conn = conn

    def send(self, obj: Any) -> None:
        try:
            self._conn.send(obj)
        except self._GONE:
            raise ParentGone from None

    def recv(self) -> Any:
        try:
            return self._conn.recv()
        except self._GONE:
            raise ParentGone from None

    def close(self) -> None:
        self._conn.close()


def start_process(process: Any) -> None:
    """`process.start()`, whole: an interrupt meanwhile is raised once it has returned
    (harness/util/held_signals.py says why)."""
    with held():
        process.start()


def stop_processes(processes: Iterable[Any], grace_s: float = _STOP_GRACE_S) -> None:
    """Stop child processes: SIGTERM (a child of `prepare_child` cleans up and exits
    quietly), then SIGKILL for any still alive after `grace_s`; all are joined."""
    processes = list(processes)
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + grace_s
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


def _child(conn: Connection, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
    prepare_child(conn)
    pipe = ParentPipe(conn)
    try:
        with child_profile(getattr(fn, "__name__", "isolated").strip("_")):
            result = fn(*args, **kwargs)
        payload: tuple = ("ok", result)
    except ParentGone:
        raise
    except BaseException as exc:  # the caller re-raises it
        payload = ("error", exc, traceback.format_exc())
    try:
        pipe.send(payload)
    except ParentGone:
        raise
    except Exception as exc:  # result or exception not picklable
        pipe.send(("error", RuntimeError(f"isolated call's outcome could not be sent back: "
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
        start_process(self.process)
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
        stop_processes([self.process])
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
        stop_processes(job.process for job in running.values())
        for job in running.values():
            job.reader.close()
