"""The default executor: every episode in a fresh process of this machine, no Ray.

It is what the harness always did: `isolated_map` for the all-oracle rollouts, the episode
servers of `harness.executors.episode_servers` for evaluation, the shared trainer in this process.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from harness.executors.episode_servers import run_episodes
from harness.protocol.episodes import RolloutResult, RolloutSpec, rollout
from harness.sim.isolation import isolated_map


class LocalExecutor:
    """Episodes and training on this machine (`--executor local`, the default)."""

    name = "local"

    def default_workers(self) -> int:
        return os.cpu_count() or 1

    def rollouts(self, specs: Sequence[RolloutSpec],
                 workers: int) -> Iterator[tuple[int, RolloutResult]]:
        return isolated_map(rollout, specs, workers=workers)

    def episodes(self, specs: Sequence[RolloutSpec], workers: int, *, method: str,
                 checkpoint: str | None, config: dict, seed: int,
                 ) -> Iterator[tuple[int, RolloutResult]]:
        return run_episodes(specs, workers, method=method, checkpoint=checkpoint,
                            config=config, seed=seed)

    def train(self, method: str, dataset: Path, config: dict[str, Any], out: Path, seed: int,
              device: str) -> None:
        train_and_save(method, dataset, config, out, seed, device)


def train_and_save(method: str, dataset: Path, config: dict[str, Any], out: Path, seed: int,
                   device: str) -> None:
    """The shared trainer through `Method.train` (checkpoints per epoch in `out`, resumed
    when they are there), then the trained policy saved in `out`: the same on any node."""
    from harness.data import DemoDataset
    from harness.methods.base import train_policy
    from harness.methods.registry import get_method

    policy = train_policy(get_method(method), DemoDataset(dataset), config, out, seed, device)
    policy.save(out)
