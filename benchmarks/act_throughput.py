"""act() throughput of every learned method, in observations per second, at batch sizes
1, 2, 4 and 8, two ways: `act_batch`, what evaluation runs (one forward pass per 8
observations, always of 8: baselines/common/policy.py), and `forward`, one pass over
exactly the batch given. The last column counts the actions of `forward` over 8
observations that differ from acting on each alone (`act_batch` of one): none, since
`act_batch` of one is a pass of 8 too.

By default the models are the tiny presets (`--preset` names another), built untrained.
`--checkpoint METHOD=DIR` measures a trained model instead (`harness train` writes DIR),
and `--dataset DIR` acts on the observations of a demonstration dataset (`harness demos`
writes it) instead of the synthetic ones of baselines/common/synthetic.py: a trained
model's maps on real observations are what decides how often an action changes. CPU only.

Run from the repository root, on an otherwise idle machine for numbers worth comparing:

    PYTHONPATH=. python benchmarks/act_throughput.py [--repeats 3] [--threads 2] \\
        [--preset small] [--checkpoint deng=runs/deng/checkpoint] [--dataset DIR]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from baselines.common.synthetic import observations as synthetic_observations
from harness.methods.registry import get_method

METHODS = ("bifold", "bifold_no_context", "deng", "cliport", "foldsformer")
BATCHES = (1, 2, 4, 8)
WAYS = ("act_batch", "forward")
SAMPLED = 32  # observations compared, one pass of 8 against alone, per method


def make_policy(name: str, checkpoints: dict[str, str], preset: str = "tiny"):
    method = get_method(name)
    if name in checkpoints:
        return method.load(checkpoints[name], seed=0)
    if preset not in method.presets:
        raise SystemExit(f"--preset {preset!r}: {name} has presets "
                         f"{', '.join(method.presets)}")
    return method.build(asdict(method.presets[preset]), seed=0)


def observations_for(name: str, count: int, dataset: str | None, seed: int) -> list:
    """`count` observations: the synthetic ones, or a dataset's steps as evaluation gives
    them to `name` (context and subgoal frames as it declares)."""
    if dataset is None:
        return synthetic_observations(count, seed=seed)
    from baselines.common.data import DemoTorchDataset
    from harness.data import DemoDataset

    method = get_method(name)
    steps = DemoTorchDataset(DemoDataset(Path(dataset)), method.context_frames,
                             with_subgoals=method.subgoal_frames, val_fraction=0.0)
    chosen = np.random.default_rng(seed).permutation(len(steps))[:count]
    return [steps.observation(int(i)) for i in chosen]


def throughput(policy, way: str, obs: list, repeats: int) -> float:
    """Observations per second of `repeats` calls of the policy's `way` on `obs` (after one
    warm-up call, which fills the text cache)."""
    act = getattr(policy, way)
    act(obs)
    start = time.perf_counter()
    for _ in range(repeats):
        act(obs)
    return len(obs) * repeats / (time.perf_counter() - start)


def changed_actions(policy, obs: list) -> int:
    """How many actions of one pass per 8 observations differ from acting alone."""
    changed = 0
    for start in range(0, len(obs), 8):
        batch = obs[start:start + 8]
        alone = [policy.act_batch([o])[0] for o in batch]
        changed += sum(a != b for a, b in zip(policy.forward(batch), alone, strict=True))
    return changed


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
    parser.add_argument("--checkpoint", action="append", default=[], metavar="METHOD=DIR")
    parser.add_argument("--dataset", default=None)
    parser.add_argument("--preset", default="tiny",
                        help="the method preset built when no checkpoint is named")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    args = parser.parse_args()
    checkpoints = parse_checkpoints(args.checkpoint)
    torch.set_num_threads(args.threads)
    source = args.dataset or "synthetic observations"
    print(f"act() throughput, observations/s ({args.preset} presets untrained unless a checkpoint "
          f"is named; {source}; CPU, {args.threads} threads)")
    print(f"{'method':<20}{'model':<11}{'way':<11}"
          + "".join(f"{f'batch {b}':>10}" for b in BATCHES) + f"{'changed':>12}")
    for name in args.methods:
        policy = make_policy(name, checkpoints, args.preset)
        model = "trained" if name in checkpoints else "untrained"
        obs = observations_for(name, max(max(BATCHES), SAMPLED), args.dataset, seed=1)
        for way in WAYS:
            rates = [throughput(policy, way, obs[:b], args.repeats) for b in BATCHES]
            changed = (f"{changed_actions(policy, obs[:SAMPLED])}/{SAMPLED}"
                       if way == "forward" else "")
            print(f"{name:<20}{model:<11}{way:<11}" + "".join(f"{r:>10.1f}" for r in rates)
                  + f"{changed:>12}")


if __name__ == "__main__":
    main()
