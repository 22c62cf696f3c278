"""Training a learned method on a remote node: one Ray task, the shared trainer inside.

Why a task and not Ray Train's TorchTrainer: the harness trains one model with one worker,
and its shared trainer (baselines/common/trainer.py) already owns checkpoints per epoch,
resume and determinism. Ray Train would add its own checkpoint and resume layer beside
it. A task with `num_gpus=1` runs `Method.train` as `harness train` does locally, writing
its checkpoints into `--out` on the shared filesystem, so a rerun resumes from them, and a
task retried after its node died resumes from the last epoch the dead node finished.

On CPU the task takes a whole node (`num_cpus` = the largest node's CPUs), as a local
training takes the whole machine: Ray sets a task's torch threads from its CPUs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import ray

from harness.executors.local import train_and_save

TRAIN_RETRIES = 3  # a lost node: the task runs again elsewhere and resumes its checkpoints


@ray.remote(max_retries=TRAIN_RETRIES)
def train_remote(method: str, dataset: str, config: dict[str, Any], out: str, seed: int,
                 device: str) -> str:
    """Train and save on this node; its id, for the driver's closing line."""
    train_and_save(method, Path(dataset), config, Path(out), seed, device)
    return ray.get_runtime_context().get_node_id()


def train_on_cluster(method: str, dataset: Path, config: dict[str, Any], out: Path, seed: int,
                     device: str) -> None:
    """Train on a GPU node (`device` cuda, or auto with a GPU in the cluster) or on a whole
    CPU node; ValueError when --device cuda finds no GPU in the cluster."""
    gpus = int(ray.cluster_resources().get("GPU", 0))
    if device == "cuda" and not gpus:
        raise ValueError("--device cuda: the Ray cluster has no GPU (ray status lists its "
                         "resources); add a GPU node or pass --device cpu")
    if gpus and device != "cpu":
        options: dict[str, Any] = {"num_gpus": 1}
    else:
        cpus = max(int(node["Resources"].get("CPU", 1)) for node in ray.nodes()
                   if node["Alive"])
        options = {"num_cpus": cpus}
    ray.get(train_remote.options(**options).remote(method, str(dataset), config, str(out),
                                                   seed, device))
