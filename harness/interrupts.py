"""Ctrl-C and SIGTERM end the harness the same way: cleanly, with one line.

SIGTERM (what `kill`, `timeout` and batch schedulers send) is raised as `Terminated`, a
KeyboardInterrupt, so every cleanup that Ctrl-C runs (a partial dataset removed, episode
processes stopped, locks released) runs for it too. The command line (harness/cli.py)
turns either into one line and the shell's exit status: 128 + the signal's number.

An exception raised by a signal handler is lost when the signal lands in code whose
exceptions Python ignores (a `__del__`, an at-fork hook: a DataLoader forking its
workers), and the command would go on as if nothing had happened. Python reports such a
loss to `sys.unraisablehook`; there the signal is sent again (`REDELIVER_S` later, outside
the code that lost it), and the lost one prints no "Exception ignored" traceback.

Once raised, the interrupt is not raised again while it unwinds: the cleanups it runs
(a partial dataset removed, episode processes stopped) must not be cut short by a
repeat. A second Ctrl-C at least `INSIST_S` after the first raises again, for an
interrupt that some code caught and dropped.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator

from harness.sim.isolation import stop_processes
from harness.util.held_signals import hold_signal

REDELIVER_S = 0.05  # after a lost interrupt, the signal is sent again this much later
INSIST_S = 2.0  # a repeat this long after the first interrupt raises again


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived."""


def exit_status(interrupt: KeyboardInterrupt) -> int:
    """130 for Ctrl-C (SIGINT), 143 for SIGTERM, as a shell reports a process they kill."""
    number = signal.SIGTERM if isinstance(interrupt, Terminated) else signal.SIGINT
    return 128 + int(number)


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """Within the block, SIGINT raises KeyboardInterrupt and SIGTERM `Terminated`, once
    (again only when it was lost, or on a repeat after `INSIST_S`); afterwards the handlers
    are restored, or, after an interrupt, left to ignore both. A no-op off the main thread,
    where Python cannot set signal handlers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    left = threading.Event()
    raised_at: list[float] = []  # when the interrupt was raised; empty while none was
    received: list[int] = []

    def handler(signum: int, frame: object) -> None:
        if left.is_set():  # a late redelivery, or a second Ctrl-C after the line
            return
        if raised_at and time.monotonic() - raised_at[0] < INSIST_S:
            return  # the first is unwinding through its cleanups: let them finish
        if hold_signal(signum):  # in harness.util.held_signals.held(): raised at its end
            return
        received[:] = [signum]
        raised_at[:] = [time.monotonic()]
        raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    def send_again(signum: int) -> None:
        if not left.wait(REDELIVER_S):
            os.kill(os.getpid(), signum)

    def unraisable(info: sys.UnraisableHookArgs) -> None:
        if not (info.exc_type and issubclass(info.exc_type, KeyboardInterrupt)):
            hook(info)
            return
        raised_at.clear()  # lost: the one sent again must raise
        threading.Thread(target=send_again, args=(received[0] if received else signal.SIGINT,),
                         daemon=True, name="fold-harness-redeliver").start()

    hook = sys.unraisablehook
    sys.unraisablehook = unraisable
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig, before in previous.items():
        if before is not signal.SIG_IGN:  # `nohup` and friends ignore SIGINT on purpose
            signal.signal(sig, handler)
    try:
        yield
    finally:
        left.set()
        sys.unraisablehook = hook
        if not received:  # after an interrupt ours stay, quiet: a redelivery may be pending
            for sig, before in previous.items():
                signal.signal(sig, before)


def close_progress_bars() -> None:
    """End the progress bars an interrupt left open (tqdm keeps a registry of the live
    ones), so the interrupted line starts a line of its own instead of joining a bar."""
    from tqdm import tqdm

    for bar in sorted(getattr(tqdm, "_instances", ()), key=lambda b: -abs(b.pos)):
        bar.close()


def stop_children() -> None:
    """Stop the child processes still running after an interrupt (a generator of episodes
    the interrupt left suspended); multiprocessing would otherwise wait for them at exit."""
    stop_processes(multiprocessing.active_children())
