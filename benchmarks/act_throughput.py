"""act() throughput of every learned method, in observations per second, at batch sizes
1, 2, 4 and 8, two ways: `alone`, one forward pass per observation, and `act_batch`, what
evaluation runs: one pass over the batch, then a pass alone for each near tie
(baselines/common/policy.py). The last column is the share of observations that needed
that second pass at batch 8.

By default the models are the tiny presets, built untrained: their maps are nearly flat,
so near ties are common and the recheck share is the worst case. `--checkpoint
METHOD=DIR` measures a trained model instead (`harness train` writes DIR). Observations
are the synthetic ones of baselines/common/synthetic.py, on the CPU.

Run from the repository root, on an otherwise idle machine for numbers worth comparing:

    PYTHONPATH=. python benchmarks/act_throughput.py [--repeats 3] [--threads 2] \\
        [--preset small] [--checkpoint deng=runs/deng/checkpoint]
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
WAYS = ("alone", "act_batch")


def make_policy(name: str, preset: str, checkpoints: dict[str, str]):
    method = get_method(name)
    if name in checkpoints:
        return method.load(checkpoints[name], seed=0)
    return method.build(asdict(method.presets[preset]), seed=0)


def throughput(policy, way: str, batch: int, repeats: int) -> tuple[float, float]:
    """Observations per second of `repeats` calls on `batch` observations (after one
    warm-up call, which fills the text cache), and the share rechecked alone."""
    obs = observations(batch, seed=1)

    def act() -> None:
        if way == "alone":
            for o in obs:
                policy.act_batch([o])
        else:
            policy.act_batch(obs)

    act()
    policy.rechecked = 0
    start = time.perf_counter()
    for _ in range(repeats):
        act()
    rate = batch * repeats / (time.perf_counter() - start)
    return rate, policy.rechecked / (batch * repeats)


def parse_checkpoints(values: list[str]) -> dict[str, str]:
    pairs = {}
    for value in values:
        name, sep, directory = value.partition("=")
        if not sep or name not in METHODS:
            raise SystemExit(f"--checkpoint {value!r}: give METHOD=DIR with METHOD one of "
                             f"{', '.join(METHODS)}")
        pairs[name] = directory
    return pairs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--preset", default="tiny")
    parser.add_argument("--checkpoint", action="append", default=[],
                        metavar="METHOD=DIR")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    args = parser.parse_args()
    checkpoints = parse_checkpoints(args.checkpoint)
    torch.set_num_threads(args.threads)
    print(f"act() throughput, observations/s ({args.preset} presets untrained unless a "
          f"checkpoint is named, CPU, {args.threads} threads)")
    print(f"{'method':<20}{'way':<11}" + "".join(f"{f'batch {b}':>10}" for b in BATCHES)
          + f"{'rechecked':>11}")
    for name in args.methods:
        policy = make_policy(name, args.preset, checkpoints)
        rates = {}
        for way in WAYS:
            results = [throughput(policy, way, b, args.repeats) for b in BATCHES]
            rates[way] = [r for r, _ in results]
            share = f"{results[-1][1]:>10.0%}" if way == "act_batch" else ""
            print(f"{name:<20}{way:<11}" + "".join(f"{r:>10.1f}" for r, _ in results)
                  + f"{share:>11}")
        ratio = rates["act_batch"][-1] / rates["alone"][-1]
        print(f"{name:<20}{'ratio':<11}{'':>30}{ratio:>9.2f}x  (act_batch / alone, batch 8)")


if __name__ == "__main__":
    main()
