"""The Ray tasks that run episodes: each one an episode server on whichever node Ray picks.

Why a task forks a server instead of simulating in itself: Ray reuses its worker
processes, and a PyBullet process that has simulated one episode does not reproduce the
next one bit for bit (docs/simulator.md). So each task forks a fresh server from the
worker's clean forkserver (`harness.sim.isolation`), exactly as the local executor does,
and the bits are the local ones.

Why tasks, not actors: a task is what Ray retries by itself. A worker process or a node
that dies mid-episode fails the task, Ray runs it again elsewhere (`MAX_RETRIES`), and the
episode starts over from its spec: an episode is a pure function of its spec and its
actions, so the retry gives the same result, and the driver, which alone appends records,
sees one result per episode. A server that dies under a live task (`IsolatedProcessDied`)
is retried the same way.

Each task returns its node's id with the result, so the driver can say where work ran.
"""

from __future__ import annotations

import time

import numpy as np
import ray

from harness.executors.episode_servers import SharedPolicy, answer_one, serve_one
from harness.executors.ray_policy import PolicyPool
from harness.methods.registry import get_method
from harness.protocol.episodes import MethodError, Reply, RolloutResult, RolloutSpec, rollout
from harness.sim.isolation import IsolatedProcessDied, run_isolated
from harness.types import Observation

MAX_RETRIES = 3  # per episode, for lost workers and nodes (Ray's default for tasks)

#: how a method's steps are answered: in the server (the oracle), by a policy actor
#: (batched methods), or by a policy made for the episode inside its task (the others)
PRIVILEGED, BATCHED, PER_EPISODE = "privileged", "batched", "per_episode"


def _node() -> str:
    return ray.get_runtime_context().get_node_id()


@ray.remote(max_retries=MAX_RETRIES, retry_exceptions=[IsolatedProcessDied])
def isolated_rollout(spec: RolloutSpec) -> tuple[str, RolloutResult]:
    """`rollout(spec)` in a fresh process: an oracle reference or a demonstration."""
    return _node(), run_isolated(rollout, spec)


@ray.remote(max_retries=MAX_RETRIES, retry_exceptions=[IsolatedProcessDied])
def play_episode(spec: RolloutSpec, how: str, pool: PolicyPool | None,
                 maker: tuple[str, str | None, dict, int]) -> tuple[str, RolloutResult]:
    """One evaluated episode; `maker` is (method, checkpoint, config, seed) as
    `harness.executors.episode_servers.run_episodes` takes them."""
    node = _node()
    if how == PRIVILEGED:
        return node, serve_one(spec, None)
    if how == BATCHED:
        assert pool is not None
        actor = pool.for_node(node, spec.plan.seed)

        def ask_actor(obs: Observation) -> tuple[Reply, float]:
            return ray.get(actor.act.remote(obs, spec.camera))

        return node, serve_one(spec, ask_actor)
    method, checkpoint, config, seed = maker
    made = SharedPolicy(get_method(method), checkpoint, dict(config), seed).for_episode(
        spec.plan.seed)
    if isinstance(made, MethodError):
        return node, RolloutResult(np.zeros((0, 3)), [], method_error=made)

    def ask_own_policy(obs: Observation) -> tuple[Reply, float]:
        started = time.perf_counter()
        reply = answer_one(made, obs, spec.camera)
        return reply, time.perf_counter() - started

    return node, serve_one(spec, ask_own_policy)
