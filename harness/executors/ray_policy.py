"""The policy of a batched method on Ray: one actor per GPU (per node on CPU), loaded once.

Why an actor: a learned policy costs an import, a checkpoint load and, on a GPU, a CUDA
context; an actor pays them once and then answers the method steps of every episode
server that asks it, as the evaluating process does locally (`harness.executors.episode_servers`).
It batches the same way: once one observation waits, the others get `gather_s` seconds to
join, then `Policy.act_batch` acts on all of them through `answer_batch`, the function
the local path uses. A batched policy keeps no per-episode state, so which actor, and
which batch, answers an observation never changes the action.

Why not Ray Serve's `@serve.batch`, which batches the same way: it needs Ray's serving
stack (`ray[serve]`: an HTTP proxy, FastAPI, uvicorn) for one asyncio queue.

Placement: with GPUs in the cluster, one actor per GPU (`num_gpus=1`); without, one actor
per node (`num_cpus=0`: on CPU the policy shares the cores with the episode servers, as it
shares them with this process locally). An episode asks the actor on its own node when
there is one, so observations stay on the node.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass
from typing import Any

import ray
from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

from harness.camera import Camera
from harness.executors.episode_servers import SharedPolicy, answer_batch
from harness.methods.base import Policy
from harness.methods.registry import get_method
from harness.protocol.episodes import MethodError, Reply
from harness.types import Observation

GATHER_S = 0.05  # as harness.executors.episode_servers.run_episodes


@ray.remote(max_restarts=-1, max_task_retries=-1)  # a lost node: reloaded elsewhere
class PolicyActor:
    """A batched method's one policy, made from a checkpoint or a config, on first use."""

    def __init__(self, method: str, checkpoint: str | None, config: dict, seed: int,
                 gather_s: float = GATHER_S) -> None:
        self._made = SharedPolicy(get_method(method), checkpoint, config, seed).shared()
        self._gather_s = gather_s
        self._waiting: list[tuple[Observation, Camera, asyncio.Future]] = []
        self._timer: asyncio.TimerHandle | None = None

    def ready(self) -> tuple[str, MethodError | None]:
        """This actor's node, and the error that making the policy raised (None: loaded)."""
        error = self._made if isinstance(self._made, MethodError) else None
        return ray.get_runtime_context().get_node_id(), error

    async def act(self, observation: Observation, camera: Camera) -> tuple[Reply, float]:
        """The reply to one method step, and its share of the batch's act seconds."""
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        self._waiting.append((observation, camera, future))
        if self._timer is None:
            self._timer = loop.call_later(self._gather_s, self._answer_waiting)
        return await future

    def _answer_waiting(self) -> None:
        batch, self._waiting, self._timer = self._waiting, [], None
        assert isinstance(self._made, Policy)  # a failed load ends every episode earlier
        cameras = {id(obs): camera for obs, camera, _ in batch}
        started = time.perf_counter()
        replies = answer_batch(self._made, [obs for obs, _, _ in batch],
                               lambda obs: cameras[id(obs)])
        per_observation = (time.perf_counter() - started) / len(batch)
        for (_, _, future), reply in zip(batch, replies, strict=True):
            future.set_result((reply, per_observation))


@dataclass(frozen=True)
class PolicyPool:
    """The policy actors of one evaluation, each with its node (picklable: Ray ships it to
    every episode task)."""

    actors: tuple[tuple[str, Any], ...]  # (node id, actor handle)

    @classmethod
    def start(cls, method: str, checkpoint: str | None, config: dict,
              seed: int) -> tuple[PolicyPool, MethodError | None]:
        """Place and load the actors; the pool and the error a load raised, if one did."""
        gpus = int(ray.cluster_resources().get("GPU", 0))
        if gpus:
            placements: list[dict[str, Any]] = [{"num_gpus": 1, "num_cpus": 0}] * gpus
        else:
            placements = [{"num_cpus": 0, "scheduling_strategy":
                           NodeAffinitySchedulingStrategy(node["NodeID"], soft=True)}
                          for node in ray.nodes() if node["Alive"]]
        actors = [PolicyActor.options(**placement).remote(method, checkpoint, config, seed)
                  for placement in placements]
        ready = ray.get([actor.ready.remote() for actor in actors])
        errors = [error for _, error in ready if error is not None]
        pool = cls(tuple((node, actor) for (node, _), actor in zip(ready, actors,
                                                                   strict=True)))
        return pool, (errors[0] if errors else None)

    def for_node(self, node: str, seed: int) -> Any:
        """The actor on `node`, or one chosen by the episode's seed when none is there."""
        here = [actor for where, actor in self.actors if where == node]
        pool = here or [actor for _, actor in self.actors]
        return pool[seed % len(pool)]

    def stop(self) -> None:
        for _, actor in self.actors:
            ray.kill(actor)
