"""Episodes per minute: the local executor with 1 and 2 workers, and Ray on this machine.

Each executor evaluates the same episodes (one method, one task, the `si` split) into its
own fresh `--out`, from one warm cache, so only the episodes are timed: the oracle
references and initial states are computed once before any timing. Figures are printed as
episodes per minute and as ratios to the local executor with one worker, with the
driver's own CPU seconds per episode (what this process spends to submit, receive, score
and record one episode; on Ray also the task round trip) and Ray's start-up and no-op task
round trip. Every run's summary.json is checked to be the local one, byte for byte.

    nice python benchmarks/ray_scaling.py [--episodes 8] [--task triangle] [--preset tiny]
        [--method random] [--ray-cpus 2]

Needs Ray (`pip install fold-harness[ray]`); docs/ray.md explains what the figures mean.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from harness.evaluation import EvalConfig, evaluate


def _timed(config: EvalConfig) -> tuple[float, float]:
    """(wall seconds, driver CPU seconds) of evaluating `config`'s episodes."""
    wall, cpu = time.perf_counter(), time.process_time()
    evaluate(config)
    return time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8, help="si episodes per run")
    parser.add_argument("--task", default="triangle")
    parser.add_argument("--preset", default="tiny")
    parser.add_argument("--method", default="random")
    parser.add_argument("--ray-cpus", type=int, default=2, help="ray.init(num_cpus=...)")
    args = parser.parse_args()
    import ray

    root = Path(tempfile.mkdtemp(prefix="fh-bench-"))
    cache = root / "cache"

    def config(name: str, workers: int, executor: str = "local") -> EvalConfig:
        return EvalConfig(method=args.method, task=args.task, out=root / name,
                          splits=("si",), episodes=args.episodes, sim_preset=args.preset,
                          workers=workers, cache_dir=cache, progress=False,
                          executor=executor)

    print(f"{args.method} on {args.task} si, preset {args.preset}, {args.episodes} episodes "
          f"per run, {os.cpu_count()} CPUs here", flush=True)
    evaluate(config("warm-up", 2))  # references and initial states: cached, untimed
    rows = {}
    for name, workers in (("local, 1 worker", 1), ("local, 2 workers", 2)):
        rows[name] = _timed(config(name.replace(", ", "-").replace(" ", ""), workers))
        print(f"  measured {name}", flush=True)
    started = time.perf_counter()
    ray.init(num_cpus=args.ray_cpus, include_dashboard=False, logging_level="WARNING")
    ray_start = time.perf_counter() - started

    @ray.remote
    def noop() -> None:
        return None

    ray.get([noop.remote() for _ in range(args.ray_cpus)])  # workers up
    started = time.perf_counter()
    for _ in range(50):
        ray.get(noop.remote())
    round_trip = (time.perf_counter() - started) / 50
    name = f"ray, {args.ray_cpus} CPUs"
    rows[name] = _timed(config("ray", args.ray_cpus, "ray"))
    ray.shutdown()

    base = args.episodes / rows["local, 1 worker"][0] * 60
    print(f"\n{'executor':18s} {'episodes/min':>12s} {'ratio':>6s} {'driver CPU s/ep':>16s}")
    for label, (wall, cpu) in rows.items():
        per_minute = args.episodes / wall * 60
        print(f"{label:18s} {per_minute:12.1f} {per_minute / base:6.2f} "
              f"{cpu / args.episodes:16.3f}")
    print(f"\nray start-up {ray_start:.1f} s (once per driver); no-op task round trip "
          f"{round_trip * 1000:.1f} ms")
    summaries = {(root / d / "summary.json").read_bytes()
                 for d in ("local-1worker", "local-2workers", "ray")}
    print("summaries byte-identical: " + ("yes" if len(summaries) == 1 else "NO"))


if __name__ == "__main__":
    main()
