"""Where the work of `demos`, `train`, `eval` and `run` executes: this machine, or Ray.

Two executors give the same bits (docs/ray.md):

* `local`, the default: episode servers forked on this machine (`harness.executors.episode_servers`,
  `harness.sim.isolation`), the method's policy in this process. It needs no Ray.
* `ray`: the same episode servers, each inside a Ray task on any node of a cluster; a
  batched method's policy in one Ray actor per GPU (or per node on CPU); training in one
  Ray task on a GPU node. Ray is an optional extra (`pip install fold-harness[ray]`), so
  nothing here imports it until `--executor ray` asks for it.

Whichever runs the episodes, this process alone scores them and appends the records, so
resuming, summaries and the cache behave the same.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Protocol

from harness.protocol.episodes import RolloutResult, RolloutSpec

EXECUTORS = ("local", "ray")
# no --ray-address: Ray's own default (docs/ray.md), RAY_ADDRESS, else the cluster `ray
# start` runs on this machine, else a Ray of this machine started for this run
DEFAULT_RAY_ADDRESS: str | None = None
RAY_INSTALL = "pip install fold-harness[ray]"


class Executor(Protocol):
    """What evaluation, demonstrations and training ask of the place they run in."""

    name: str

    def default_workers(self) -> int:
        """Episodes at once when `--workers` is not given."""

    def rollouts(self, specs: Sequence[RolloutSpec],
                 workers: int) -> Iterator[tuple[int, RolloutResult]]:
        """`(index, rollout(spec))` as they finish, each in a fresh process: the oracle
        references and the demonstrations."""

    def episodes(self, specs: Sequence[RolloutSpec], workers: int, *, method: str,
                 checkpoint: str | None, config: dict, seed: int,
                 ) -> Iterator[tuple[int, RolloutResult]]:
        """`(index, result)` of evaluated episodes as they finish, as
        `harness.executors.episode_servers.run_episodes` gives them."""

    def train(self, method: str, dataset: Path, config: dict[str, Any], out: Path, seed: int,
              device: str) -> None:
        """Train `method` on `dataset` with the shared trainer and save it in `out`."""


def get_executor(name: str = "local", ray_address: str | None = None) -> Executor:
    """The executor called `name`; a one-line ValueError for a bad name or address, or for
    `ray` without Ray installed (connecting to the cluster happens here, once)."""
    if name not in EXECUTORS:
        raise ValueError(f"unknown executor {name!r}; valid executors: {', '.join(EXECUTORS)}")
    if name == "local":
        if ray_address is not None:
            raise ValueError(f"--ray-address {ray_address} needs --executor ray (the "
                             "executor is local)")
        from harness.executors.local import LocalExecutor

        return LocalExecutor()
    try:
        import ray  # noqa: F401
    except ImportError as err:
        raise ValueError(f"--executor ray needs Ray, which is not installed here: "
                         f"{RAY_INSTALL}") from err
    from harness.executors.ray_executor import RayExecutor

    return RayExecutor.connect(DEFAULT_RAY_ADDRESS if ray_address is None else ray_address)
