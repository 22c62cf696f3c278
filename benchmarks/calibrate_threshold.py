"""What the 0.0125 m success threshold means on this simulator's cloth.

Runs the oracle with its pick (and place) displaced by a few distances in a seeded random
horizontal direction and prints, per task, the mean step error against the undisplaced
oracle reference and the success rate at the threshold. Run:

    python benchmarks/calibrate_threshold.py --preset default --episodes 4
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from harness.evaluation import EvalConfig, evaluate
from harness.protocol.metrics import SUCCESS_THRESHOLD_M
from tasks import list_tasks

OFFSETS_M = (0.0, 0.005, 0.01, 0.02, 0.03, 0.05)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="default")
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--tasks", default=",".join(list_tasks()))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=Path(".cache/fold-harness"))
    args = parser.parse_args()
    print(f"preset {args.preset}, {args.episodes} si episodes per task, threshold "
          f"{SUCCESS_THRESHOLD_M * 1000:.1f} mm")
    header = "| task | " + " | ".join(f"{o * 100:.1f} cm" for o in OFFSETS_M) + " |"
    print(header)
    print("|" + "---|" * (len(OFFSETS_M) + 1))
    with tempfile.TemporaryDirectory() as tmp:
        for task in args.tasks.split(","):
            cells, start = [], time.perf_counter()
            for offset in OFFSETS_M:
                summary = evaluate(EvalConfig(
                    method="oracle", task=task, out=Path(tmp) / f"{task}-{offset}",
                    splits=("si",), episodes=args.episodes, sim_preset=args.preset,
                    method_config={"pick_offset_m": offset} if offset else {},
                    workers=args.workers, cache_dir=args.cache, progress=False))
                stats = summary["splits"]["si"]
                cells.append(f"{stats['mean_error_m'] * 1000:.1f} mm / "
                             f"{stats['success_rate'] * 100:.0f}%")
            print(f"| {task} | " + " | ".join(cells) + f" |  ({time.perf_counter() - start:.0f} s)")
    print("cells: mean step error vs the exact oracle / success rate at the threshold")


if __name__ == "__main__":
    main()
