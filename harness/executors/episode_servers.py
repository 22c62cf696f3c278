"""Episode servers: many episodes at once, each in its own simulator process, one policy.

Why: loading a policy inside every episode's process costs one import, one checkpoint
load and, on a GPU, one CUDA context per episode. Here each episode runs in a fresh
server process (forked from the clean forkserver of `harness.sim.isolation`, so episodes
stay bit-for-bit reproducible), which owns the simulator and performs the oracle's steps
itself; the method's policy lives in this process and acts on the observations of all
running servers at once.

Where the policy lives, by the method's class attributes (`harness.methods.base.Method`):

* `privileged` (the oracle): in each server, one per episode, since privileged
  observations never leave the server;
* `batched`: here, built or loaded once, acting through `Policy.act_batch` on every
  observation that is waiting when it is asked;
* neither (plugins written before batching, the scripted floors): here, one policy per
  episode, built or loaded with the episode's seed and reset at its start, exactly as
  when the episode ran in one process.

Results do not depend on `workers` or on how observations are batched: a server's bits
depend only on its spec and on the actions it gets, and each action depends only on its
observation (tests/harness/test_episode_servers.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait

import numpy as np

from harness.methods.base import Method, Policy
from harness.methods.registry import get_method
from harness.protocol.action_checks import check_action, task_max_arms
from harness.protocol.episodes import (
    MethodError,
    Reply,
    RolloutResult,
    RolloutSpec,
    make_policy,
    serve_episode,
)
from harness.sim.isolation import (
    IsolatedProcessDied,
    ParentPipe,
    _context,
    prepare_child,
    start_process,
    stop_processes,
)
from harness.types import Observation
from harness.util.profiling import child_profile


@dataclass
class _Server:
    """One running episode: its process, its pipe, and its own policy where it has one."""

    index: int
    spec: RolloutSpec
    process: object
    conn: Connection
    policy: Policy | None = None  # per-episode policies only
    waiting: Observation | None = None  # the observation it asked an action for
    started: float = 0.0  # time.monotonic() at its start
    act_seconds: list[float] = field(default_factory=list)  # per answered observation


@dataclass
class SharedPolicy:
    """How the policies of a run are made: once (batched) or per episode."""

    method: Method
    checkpoint: str | None
    config: dict
    seed: int
    _shared: Policy | None = field(default=None, repr=False)
    _shared_error: MethodError | None = field(default=None, repr=False)

    def _make(self, seed: int) -> Policy:
        return make_policy(self.method, self.checkpoint, self.config, seed)

    def shared(self) -> Policy | MethodError:
        """The batched method's one policy, made on first use (its error, if it fails)."""
        if self._shared is None and self._shared_error is None:
            try:
                self._shared = self._make(self.seed)
                self._shared.reset()
            except Exception as exc:
                self._shared_error = MethodError.current(exc, None)
        return self._shared if self._shared is not None else self._shared_error

    def for_episode(self, seed: int) -> Policy | MethodError:
        """A fresh per-episode policy, reset, or the error that making it raised."""
        try:
            policy = self._make(seed)
            policy.reset()
        except Exception as exc:
            return MethodError.current(exc, None)
        return policy


def answer_one(policy: Policy, obs: Observation, camera) -> Reply:
    """One `act`, checked; the method's exception becomes its episode's error."""
    try:
        return _checked(policy.act(obs), camera, obs.task)
    except Exception as exc:
        return MethodError.current(exc, obs.step_index)


def answer_batch(policy: Policy, observations: list[Observation], camera_of) -> list[Reply]:
    """Act on a batch; when the batch raises, act one by one to find whose step did (a
    batched policy keeps no per-episode state, so acting again changes nothing)."""
    try:
        actions = policy.act_batch(observations)
        if len(actions) != len(observations):
            raise ValueError(f"act_batch returned {len(actions)} actions for "
                             f"{len(observations)} observations")
    except Exception:
        return [answer_one(policy, obs, camera_of(obs)) for obs in observations]
    return [_checked(a, camera_of(o), o.task)
            for a, o in zip(actions, observations, strict=True)]


def _checked(action: object, camera, task: str) -> Reply:
    """The action, or its refusal: anything that is not a valid Action never reaches a
    server (it might not even be picklable). A bimanual task allows both arms."""
    refusal = check_action(action, camera, task_max_arms(task))
    return refusal if refusal is not None else action  # type: ignore[return-value]


def run_episodes(specs: Sequence[RolloutSpec], workers: int = 1, *, method: str | None = None,
                 checkpoint: str | None = None, config: dict | None = None,
                 seed: int = 0, gather_s: float = 0.05) -> Iterator[tuple[int, RolloutResult]]:
    """Yield `(index, result)` for every spec as episodes finish, at most `workers` at once.

    All specs run the same method (`method`, default the specs' own), made from
    `checkpoint` or `config` as `harness eval` gives them. Once one episode waits for an
    action, the others get up to `gather_s` seconds to join its batch (a larger batch is
    cheaper per observation on a GPU; the results are the same either way). A server that
    dies without a result raises `IsolatedProcessDied`; the other servers are then stopped.
    """
    if not specs:
        return
    name = method or specs[0].method
    chosen = get_method(name)
    maker = SharedPolicy(chosen, checkpoint, dict(config or {}), seed)
    policy_here = chosen.privileged
    ctx = _context()
    todo = list(enumerate(specs))
    todo.reverse()
    running: dict[Connection, _Server] = {}
    limit = max(1, workers)

    def start(index: int, spec: RolloutSpec) -> RolloutResult | None:
        """Start the server of `spec`; a result now when its policy cannot be made."""
        policy = None
        if not policy_here and not chosen.batched:
            made = maker.for_episode(spec.plan.seed)
            if isinstance(made, MethodError):
                return RolloutResult(np.zeros((0, 3)), [], method_error=made)
            policy = made
        elif not policy_here:
            made = maker.shared()
            if isinstance(made, MethodError):
                return RolloutResult(np.zeros((0, 3)), [], method_error=made)
        parent, child = ctx.Pipe(duplex=True)
        process = ctx.Process(target=_serve, args=(child, spec, policy_here),
                              name=f"fold-harness-episode-{index}")
        start_process(process)
        child.close()
        running[parent] = _Server(index, spec, process, parent, policy,
                                  started=time.monotonic())
        return None

    try:
        while todo or running:
            while todo and len(running) < limit:
                index, spec = todo.pop()
                early = start(index, spec)
                if early is not None:
                    yield index, early
            if not running:
                continue
            ready = wait(list(running))
            deadline = None
            # collect what is sent, so one call acts on every waiting episode
            while ready:
                for conn in ready:
                    server = running[conn]  # type: ignore[index]
                    try:
                        kind, payload = conn.recv()
                    except EOFError:
                        raise IsolatedProcessDied(
                            f"episode server {server.index} exited with code "
                            f"{_exit_code(server)} without a result") from None
                    if kind == "act":
                        server.waiting = payload
                    else:  # "done"
                        del running[conn]  # type: ignore[arg-type]
                        conn.close()
                        server.process.join()  # type: ignore[attr-defined]
                        payload.episode_seconds = time.monotonic() - server.started
                        payload.act_seconds = server.act_seconds
                        yield server.index, payload
                idle = [c for c, s in running.items() if s.waiting is None]
                if deadline is None and len(idle) < len(running):
                    deadline = time.monotonic() + gather_s
                left = 0.0 if deadline is None else max(0.0, deadline - time.monotonic())
                ready = wait(idle, timeout=left) if idle else []
            _answer([s for s in running.values() if s.waiting is not None], maker,
                    chosen.batched)
    finally:  # an error, an interrupt, or the consumer left: stop what still runs
        stop_processes(server.process for server in running.values())
        for server in running.values():
            server.conn.close()


def _answer(waiting: list[_Server], maker: SharedPolicy, batched: bool) -> None:
    """Act for every waiting server and send each its reply."""
    if not waiting:
        return
    cameras = {id(s.waiting): s.spec.camera for s in waiting}

    def camera_of(obs: Observation):
        return cameras[id(obs)]

    if batched:
        policy = maker.shared()
        assert isinstance(policy, Policy)
        t0 = time.perf_counter()
        replies = answer_batch(policy, [s.waiting for s in waiting], camera_of)  # type: ignore[misc]
        per_observation = (time.perf_counter() - t0) / len(waiting)
        for server in waiting:
            server.act_seconds.append(per_observation)
    else:  # each episode's own policy, one observation at a time, as in one process
        replies = []
        for s in waiting:
            t0 = time.perf_counter()
            replies.append(answer_one(s.policy, s.waiting, s.spec.camera))  # type: ignore[arg-type]
            s.act_seconds.append(time.perf_counter() - t0)
    for server, reply in zip(waiting, replies, strict=True):
        server.waiting = None
        server.conn.send(reply)


def serve_one(spec: RolloutSpec, answer: Callable[[Observation], tuple[Reply, float]] | None,
              ) -> RolloutResult:
    """Run one episode in a fresh server process and answer its method steps here.

    The one-episode form of `run_episodes`, for an executor that places each episode
    elsewhere (a Ray task, harness/executors/ray_episodes.py): the same server, pipe and
    protocol, so the same bits. `answer(observation)` gives the reply and the seconds it
    took; None means the method acts inside the server (privileged, the oracle). A server
    that dies without a result raises `IsolatedProcessDied`.
    """
    parent, child = _context().Pipe(duplex=True)
    process = _context().Process(target=_serve, args=(child, spec, answer is None),
                                 name="fold-harness-episode")
    started = time.monotonic()
    start_process(process)
    child.close()
    act_seconds: list[float] = []
    try:
        while True:
            try:
                kind, payload = parent.recv()
            except EOFError:
                process.join(timeout=5)
                raise IsolatedProcessDied(f"episode server exited with code "
                                          f"{process.exitcode} without a result") from None
            if kind == "done":
                process.join()
                payload.episode_seconds = time.monotonic() - started
                payload.act_seconds = act_seconds
                return payload
            assert answer is not None  # a privileged server never asks
            reply, seconds = answer(payload)
            act_seconds.append(seconds)
            parent.send(reply)
    finally:
        stop_processes([process])
        parent.close()


def _serve(conn: Connection, spec: RolloutSpec, policy_here: bool) -> None:
    """An episode server's entry point: `serve_episode`, quiet on Ctrl-C and when the
    harness that started it is gone (harness.sim.isolation.prepare_child)."""
    prepare_child(conn)
    try:
        with child_profile("server"):
            serve_episode(ParentPipe(conn), spec, policy_here)  # type: ignore[arg-type]
    finally:
        conn.close()


def _exit_code(server: _Server) -> int | None:
    server.process.join(timeout=5)  # type: ignore[attr-defined]
    return server.process.exitcode  # type: ignore[attr-defined]
