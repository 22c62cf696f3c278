"""act() throughput of every learned method, in observations per second, at batch sizes
1, 2, 4 and 8: the tiny preset's models, built untrained, on the CPU, acting on the
synthetic observations of baselines/common/synthetic.py through `Policy.act_batch`, one
forward pass per batch (baselines/common/policy.py).

    python benchmarks/act_throughput.py [--repeats 3] [--threads 2]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict

import torch

from baselines.common.synthetic import observations
from harness.methods.registry import get_method

METHODS = ("bifold", "bifold_no_context", "deng", "cliport", "foldsformer")
BATCHES = (1, 2, 4, 8)


def throughput(name: str, batch: int, repeats: int) -> float:
    """Observations per second of `repeats` act_batch calls of `batch` observations (after
    one warm-up call, which fills the text cache)."""
    method = get_method(name)
    policy = method.build(asdict(method.presets["tiny"]), seed=0)
    obs = observations(batch, seed=1)
    policy.act_batch(obs)
    start = time.perf_counter()
    for _ in range(repeats):
        policy.act_batch(obs)
    return batch * repeats / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"act() throughput, observations/s (tiny presets, untrained, CPU, "
          f"{args.threads} threads)")
    print(f"{'method':<20}" + "".join(f"{f'batch {b}':>10}" for b in BATCHES))
    for name in METHODS:
        rates = [throughput(name, b, args.repeats) for b in BATCHES]
        print(f"{name:<20}" + "".join(f"{r:>10.1f}" for r in rates))


if __name__ == "__main__":
    main()
