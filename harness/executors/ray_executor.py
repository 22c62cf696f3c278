"""`--executor ray`: the episodes, the policy and training of a run on a Ray cluster.

This process stays the driver, as it is locally: it submits the episodes as Ray tasks
(harness/executors/ray_episodes.py), at most `workers` at once (Ray's pattern for
bounding pending tasks with `ray.wait`; a task blocked on its policy gives its CPU back,
so Ray alone would start more), takes each result as it finishes, and the caller scores
it and appends its record. Nothing remote writes a record, so a resumed run, a retried
episode and a run on any number of nodes give the same records and summary.

Paths travel as they are, made absolute: the cache, the checkpoint and the dataset must be
on a filesystem every node mounts at the same path (docs/ray.md says why the cache is a
shared path and not Ray's object store).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import sys
from collections import Counter, deque
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import ray
from tqdm import tqdm

from harness.executors.ray_episodes import (
    BATCHED,
    MAX_RETRIES,
    PER_EPISODE,
    PRIVILEGED,
    isolated_rollout,
    play_episode,
)
from harness.executors.ray_policy import PolicyPool
from harness.executors.ray_training import train_on_cluster
from harness.methods.registry import get_method
from harness.protocol.episodes import RolloutResult, RolloutSpec
from harness.sim.isolation import IsolatedProcessDied


class RayExecutor:
    """Episodes as Ray tasks, a batched policy as Ray actors, training as a Ray task."""

    name = "ray"

    @classmethod
    def connect(cls, address: str | None) -> RayExecutor:
        """Join the cluster at `address` (Ray's own meanings: `auto`, `local`, HOST:PORT,
        ray://HOST:PORT), once per process; a one-line ValueError when it cannot.

        None is what `ray.init()` does with no address: RAY_ADDRESS, else the cluster
        `ray start` runs on this machine, else a new Ray of this machine only, so that
        `--executor ray` works on a workstation with nothing started first."""
        if not ray.is_initialized():
            # a Ray started here for this run only needs no dashboard (a dozen processes);
            # Ray ignores the option when it joins a running cluster instead
            options = {"include_dashboard": False} if address in (None, "local") else {}
            try:
                ray.init(address=address, logging_level=logging.WARNING, **options)
            except Exception as err:  # every failure here is the environment's: one line
                detail = " ".join(str(err).split())
                where = ("start or join a Ray (no --ray-address)" if address is None
                         else f"join a Ray cluster at --ray-address {address}")
                raise ValueError(
                    f"cannot {where} ({type(err).__name__}: {detail}); start one with "
                    "`ray start --head` (docs/ray.md), or pass --ray-address local for a "
                    "Ray of this machine only") from err
        return cls()

    def default_workers(self) -> int:
        """Every CPU of the cluster: one episode server per core, as locally."""
        return max(1, int(ray.cluster_resources().get("CPU", 1)))

    def rollouts(self, specs: Sequence[RolloutSpec],
                 workers: int) -> Iterator[tuple[int, RolloutResult]]:
        yield from _as_finished(lambda spec: isolated_rollout.remote(_portable(spec)),
                                specs, workers, "oracle rollouts")

    def episodes(self, specs: Sequence[RolloutSpec], workers: int, *, method: str,
                 checkpoint: str | None, config: dict, seed: int,
                 ) -> Iterator[tuple[int, RolloutResult]]:
        if not specs:
            return
        chosen = get_method(method)
        how = PRIVILEGED if chosen.privileged else BATCHED if chosen.batched else PER_EPISODE
        checkpoint = _absolute(checkpoint)
        maker = (method, checkpoint, dict(config), seed)
        pool = None
        if how == BATCHED:
            pool, error = PolicyPool.start(method, checkpoint, dict(config), seed)
            if error is not None:  # as locally: no episode starts without its policy
                pool.stop()
                for index in range(len(specs)):
                    yield index, RolloutResult(np.zeros((0, 3)), [], method_error=error)
                return
        try:
            yield from _as_finished(
                lambda spec: play_episode.remote(_portable(spec), how, pool, maker),
                specs, workers, "episodes")
        finally:
            if pool is not None:
                pool.stop()

    def train(self, method: str, dataset: Path, config: dict[str, Any], out: Path, seed: int,
              device: str) -> None:
        train_on_cluster(method, Path(os.path.abspath(dataset)), config,
                         Path(os.path.abspath(out)), seed, device)


def _as_finished(submit: Callable[[RolloutSpec], Any], specs: Sequence[RolloutSpec],
                 workers: int, what: str) -> Iterator[tuple[int, RolloutResult]]:
    """`(index, result)` as tasks finish, at most `workers` in flight; the rest cancelled
    when the caller stops early (--fail-fast, an exception, a killed driver's Ray job)."""
    todo = deque(enumerate(specs))
    pending: dict[Any, int] = {}
    nodes: Counter[str] = Counter()
    try:
        while todo or pending:
            while todo and len(pending) < max(1, workers):
                index, spec = todo.popleft()
                pending[submit(spec)] = index
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                index = pending.pop(ref)
                node, result = _result(ref, index)
                nodes[node] += 1
                yield index, result
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
    if nodes:
        tqdm.write(f"ray: {sum(nodes.values())} {what} ran on {len(nodes)} "
                   f"node{'s' if len(nodes) != 1 else ''}", file=sys.stderr)


def _result(ref: Any, index: int) -> tuple[str, RolloutResult]:
    """A task's (node, result); a task that lost its worker more than MAX_RETRIES times
    raises IsolatedProcessDied, as a dead server does locally."""
    try:
        return ray.get(ref)
    except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError,
            ray.exceptions.OwnerDiedError) as err:
        raise IsolatedProcessDied(f"episode {index} lost its Ray worker {MAX_RETRIES + 1} "
                                  f"times ({type(err).__name__})") from err


def _absolute(path: str | None) -> str | None:
    """`path` for any node: a relative path would resolve against each worker's own
    working directory (where `ray start` ran)."""
    return None if path is None else os.path.abspath(path)


def _portable(spec: RolloutSpec) -> RolloutSpec:
    return dataclasses.replace(spec, state_cache=_absolute(spec.state_cache),
                               checkpoint=_absolute(spec.checkpoint))
