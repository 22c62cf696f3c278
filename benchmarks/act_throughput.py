"""act() throughput of every learned method, in observations per second, at batch sizes
1, 2, 4 and 8: the tiny preset's models, built untrained, on the CPU, acting on the
synthetic observations of baselines/common/synthetic.py two ways: `act_batch`, what
evaluation runs (one forward pass per observation), and `forward`, one pass over the whole
batch, which is faster but not bit-identical to acting alone (baselines/common/policy.py).

Run from the repository root, on an otherwise idle machine for numbers worth comparing:

    PYTHONPATH=. python benchmarks/act_throughput.py [--repeats 3] [--threads 2]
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


WAYS = ("act_batch", "forward")


def throughput(name: str, way: str, batch: int, repeats: int) -> float:
    """Observations per second of `repeats` calls of the policy's `way` on `batch`
    observations (after one warm-up call, which fills the text cache)."""
    method = get_method(name)
    policy = method.build(asdict(method.presets["tiny"]), seed=0)
    act = getattr(policy, way)
    obs = observations(batch, seed=1)
    act(obs)
    start = time.perf_counter()
    for _ in range(repeats):
        act(obs)
    return batch * repeats / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"act() throughput, observations/s (tiny presets, untrained, CPU, "
          f"{args.threads} threads)")
    print(f"{'method':<20}{'way':<11}" + "".join(f"{f'batch {b}':>10}" for b in BATCHES))
    for name in METHODS:
        for way in WAYS:
            rates = [throughput(name, way, b, args.repeats) for b in BATCHES]
            print(f"{name:<20}{way:<11}" + "".join(f"{r:>10.1f}" for r in rates))


if __name__ == "__main__":
    main()
