"""Training throughput against DataLoader workers, on real demonstrations.

    python benchmarks/loader_workers.py .cache/fold-harness/datasets/all-ef3b9aca9a5081b8
    python benchmarks/loader_workers.py DATASET --method cliport --workers 0,1,2 --batches 8
    python benchmarks/loader_workers.py DATASET --method-config '{"patch_size": 8}'

With `num_workers` 0 (the default of every method's options) the training process builds
each batch (the shared augmentation, a method's per-sample inputs such as Deng's graph
sampling) and then runs the model, one after the other; with 1 or more, DataLoader
processes build the next batches while the model runs. This script times the same
`--batches` training steps of a method's preset (forward, backward, optimiser step, on the
CPU) at each worker count, after `--warmup` untimed steps, and prints samples per second
and each count's speed over 0 workers. The samples are spread evenly over the trainer's own
train split (with augmentation; a multi-task dataset stores its tasks one after another),
so every count sees the same batches of every task.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from torch.utils.data import DataLoader, Subset

from harness.data import DemoDataset
from harness.methods.config import resolve_config
from harness.methods.registry import get_method

# the learned methods: each is a LearnedMethod (baselines/common/learned.py), whose
# `datasets`, `new_model` and `parts().loss` are the trainer's own
METHODS = ("bifold", "bifold_no_context", "deng", "cliport", "foldsformer")


def _parse_workers(text: str) -> list[int]:
    try:
        counts = [int(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--workers wants counts like 0,1 (got {text!r})") from None
    if not counts or min(counts) < 0:
        raise argparse.ArgumentTypeError(f"--workers wants counts of 0 or more (got {text!r})")
    return counts


def time_steps(method, config, train, workers: int, batches: int, warmup: int
               ) -> tuple[float, int]:
    """(seconds, samples) of up to `batches` training steps with `workers` DataLoader
    processes (fewer where the train split is short)."""
    model = method.new_model(config, method.context_frames, 0)
    model.train()
    loss_fn = method.parts().loss(config)
    optimiser = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad],
                                  lr=config.lr)
    count = min((batches + warmup) * config.batch_size, len(train))
    spread = torch.linspace(0, len(train) - 1, count).round().long().tolist()
    loader = DataLoader(Subset(train, spread), batch_size=config.batch_size,
                        num_workers=workers)
    start = None
    for step, batch in enumerate(loader):
        if step == warmup:
            start = time.perf_counter()
        loss = loss_fn(model, batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    if start is None:
        raise SystemExit("loader_workers: the dataset has fewer than --warmup + 1 batches")
    return time.perf_counter() - start, count - warmup * config.batch_size


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="a demonstration dataset directory")
    parser.add_argument("--method", choices=METHODS, default="deng")
    parser.add_argument("--preset", default="small")
    parser.add_argument("--method-config", type=json.loads, default={},
                        help="JSON overrides of the preset, as `harness train` takes them")
    parser.add_argument("--workers", type=_parse_workers, default=[0, 1],
                        help="comma-separated DataLoader worker counts (default 0,1)")
    parser.add_argument("--batches", type=int, default=10, help="timed steps per count")
    parser.add_argument("--warmup", type=int, default=2, help="untimed steps first")
    args = parser.parse_args(argv)
    if args.batches < 1 or args.warmup < 0:
        parser.error(f"--batches must be at least 1 and --warmup 0 or more "
                     f"(got {args.batches} and {args.warmup})")
    method = get_method(args.method)
    try:  # the presets and one-line refusals of `harness train --method-config`
        config = method.config_class(**resolve_config(method, args.preset,
                                                      args.method_config))
    except ValueError as err:
        parser.error(str(err))
    train, _ = method.datasets(DemoDataset(args.dataset), config, 0)
    print(f"{args.method} `{args.preset}`: {args.batches} steps of {config.batch_size} "
          f"samples after {args.warmup} untimed, torch threads {torch.get_num_threads()}")
    print("| DataLoader workers | seconds | samples/s | speed over 0 workers |")
    print("|---:|---:|---:|---:|")
    base = None
    for workers in args.workers:
        seconds, samples = time_steps(method, config, train, workers, args.batches,
                                      args.warmup)
        rate = samples / seconds
        base = rate if workers == 0 else base
        ratio = f"{rate / base:.2f}x" if base else "n/a (0 not timed first)"
        print(f"| {workers} | {seconds:.1f} | {rate:.2f} | {ratio} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
