"""How often the simulator diverges under the `random` policy: the floor of every learner.

A diverged episode counts against the method, so an unstable simulator takes points from
any imperfect policy. This script rolls out method "random" (uniform pick on the cloth
mask, uniform place in the image) over N si episodes per task, each in a fresh process,
and prints per task the episodes run, how many diverged, the causes, and how many physics
steps the contact-glitch guard repaired (docs/simulator.md). Target: 0 diverged.

    nice python benchmarks/random_divergence.py [--episodes 50] [--preset default]
        [--tasks corner half ...] [--workers 2] [--first-seed 0]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

from harness.episodes import RolloutResult, RolloutSpec, rollout
from harness.sim.isolation import isolated_map
from tasks import get_task, list_tasks


def _outcome(spec: RolloutSpec) -> tuple[str | None, int | None, int]:
    """(divergence message or None, step index, repaired physics steps) of one random
    rollout (runs isolated)."""
    result: RolloutResult = rollout(spec)
    return (result.diverged, result.diverged_at_step,
            sum(step.repaired_steps for step in result.steps))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="si episodes per task")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--preset", default="default")
    parser.add_argument("--tasks", nargs="+", default=list_tasks())
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    print(f"random policy, si split, preset {args.preset}, {args.episodes} episodes per task "
          f"(seeds {args.first_seed}..{args.first_seed + args.episodes - 1})", flush=True)
    rows = []
    for name in args.tasks:
        task = get_task(name)
        specs = [RolloutSpec(plan=task.plan("si", seed), method="random",
                             sim_preset=args.preset)
                 for seed in range(args.first_seed, args.first_seed + args.episodes)]
        t0 = time.perf_counter()
        causes: Counter[str] = Counter()
        repaired = 0
        for i, (message, step, repairs) in isolated_map(_outcome, specs, workers=args.workers):
            repaired += repairs
            if message is not None:
                cause = message.split("(", 1)[1].split(")", 1)[0] if "(" in message else message
                causes[cause] += 1
                print(f"  {name} seed {args.first_seed + i} step {step}: {message}", flush=True)
        seconds = time.perf_counter() - t0
        rows.append((name, len(specs), sum(causes.values()), causes, repaired, seconds))
        print(f"  {name}: {sum(causes.values())} of {len(specs)} diverged "
              f"({seconds:.0f} s)", flush=True)
    print("\n| task | episodes | diverged | causes | repaired steps | seconds |")
    print("|---|---:|---:|---|---:|---:|")
    for name, n, bad, causes, repaired, seconds in rows:
        text = ", ".join(f"{c} {k}" for c, k in sorted(causes.items())) or "-"
        print(f"| {name} | {n} | {bad} | {text} | {repaired} | {seconds:.0f} |")
    total = sum(r[2] for r in rows)
    print(f"\ntotal: {total} of {sum(r[1] for r in rows)} episodes diverged")


if __name__ == "__main__":
    main()
