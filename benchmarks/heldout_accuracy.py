"""How far a trained checkpoint's picks and places land from the demonstrator's, per task,
on the demonstration episodes its training held out for validation.

Why: a success rate says that a fold failed, not whether the pick or the place was wrong,
nor by how much. On the default camera a pixel is about 3.7 mm of table, and a Triangle step
needs its place within 1 to 2 cm to pass the 12.5 mm threshold (results/README.md, "Where
the picks and places land"): a table of pixel errors per task says which head to work on.

The observations are the ones evaluation would give at those steps
(`harness.protocol.demo_observations.demo_observation`), so no simulator runs; the held-out episodes
are the trainer's own validation split (`baselines.common.data.DemoTorchDataset`, split
"val", the seed and fraction from the checkpoint), so none of them was trained on.
`--split train` measures the episodes it trained on instead (`--max-episodes` of them, spread
evenly over the tasks): a head that misses there too is under-fitted, not over-fitted.

    python benchmarks/heldout_accuracy.py runs/deng-all-small/checkpoint
    python benchmarks/heldout_accuracy.py runs/deng-all-small/checkpoint --split train \
        --max-episodes 24
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from baselines.common.data import DemoTorchDataset
from harness.data import DemoDataset
from harness.methods.registry import get_method
from harness.protocol.demo_observations import demo_observation

WITHIN_PX = (2, 4, 8)  # about 0.7, 1.5 and 3 cm of table on the default camera


def _training(checkpoint: Path) -> dict:
    path = checkpoint / "training.json"
    if not path.exists():
        raise SystemExit(f"heldout_accuracy: {checkpoint} has no training.json; give the "
                         "directory `harness train --out` wrote")
    return json.loads(path.read_text())


def _row(task: str, pick: list[float], place: list[float]) -> str:
    def cells(errors: list[float]) -> str:
        e = np.asarray(errors)
        within = " / ".join(f"{100 * np.mean(e <= px):.0f}" for px in WITHIN_PX)
        return f"{np.median(e):.1f} | {e.mean():.1f} | {within}"
    return f"| {task} | {len(pick)} | {cells(pick)} | {cells(place)} |"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path, help="a `harness train` output directory")
    parser.add_argument("--dataset", type=Path, default=None,
                        help="the demonstrations (default: the one training.json names)")
    parser.add_argument("--split", choices=("val", "train"), default="val",
                        help="the held-out episodes (default) or the trained-on ones")
    parser.add_argument("--max-episodes", type=int, default=None,
                        help="measure at most this many episodes (default: all)")
    parser.add_argument("--json", type=Path, default=None,
                        help="also write the table's numbers to this file")
    args = parser.parse_args(argv)
    if args.max_episodes is not None and args.max_episodes < 1:
        parser.error(f"--max-episodes must be at least 1 (got {args.max_episodes})")
    training = _training(args.checkpoint)
    method = get_method(training["method"])
    policy = method.load(args.checkpoint, seed=0)
    dataset = DemoDataset(args.dataset or training["dataset"])
    val_fraction = float(training["config"].get("val_fraction", 0.0))
    # the trainer's own split (its samples are (dataset, episode, step) keys)
    chosen = DemoTorchDataset(dataset, context_frames=0, split=args.split,
                              val_fraction=val_fraction, seed=int(training["seed"]))
    if not chosen.samples:
        print(f"heldout_accuracy: the checkpoint's {args.split} split has no episodes "
              f"(val_fraction {val_fraction}); nothing to measure", file=sys.stderr)
        return 2
    taught_steps = defaultdict(list)
    for _, e, s in chosen.samples:
        taught_steps[e].append(s)
    episodes = sorted(taught_steps)
    if args.max_episodes is not None and args.max_episodes < len(episodes):
        # evenly spread, since a multi-task dataset stores its tasks one after another
        spread = np.linspace(0, len(episodes) - 1, args.max_episodes).round().astype(int)
        episodes = [episodes[i] for i in spread]
    pick_err: dict[str, list[float]] = defaultdict(list)
    place_err: dict[str, list[float]] = defaultdict(list)
    for index in episodes:
        episode = dataset.episode(index)
        policy.reset()
        for step in taught_steps[index]:
            demo = episode.steps[step]
            action = policy.act(demo_observation(episode, step, method.context_frames))
            acted = action.arms()[demo.arm]
            pick_err[episode.task].append(float(np.linalg.norm(
                np.subtract(acted.pick, demo.pick_px))))
            place_err[episode.task].append(float(np.linalg.norm(
                np.subtract(acted.place, demo.place_px))))
    which = "held-out" if args.split == "val" else "trained-on"
    print(f"{training['method']} ({args.checkpoint}): {len(episodes)} {which} episodes, "
          f"pixel distance of the pick and of the place to the demonstrator's")
    within = " / ".join(f"<={px}" for px in WITHIN_PX)
    print(f"| task | steps | pick median px | pick mean px | pick % {within} px "
          f"| place median px | place mean px | place % {within} px |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for task in sorted(pick_err):
        print(_row(task, pick_err[task], place_err[task]))
    every_pick = [e for errors in pick_err.values() for e in errors]
    every_place = [e for errors in place_err.values() for e in errors]
    print(_row("all", every_pick, every_place))
    if args.json is not None:
        rows = {task: _numbers(pick_err[task], place_err[task]) for task in sorted(pick_err)}
        rows["all"] = _numbers(every_pick, every_place)
        args.json.write_text(json.dumps({"checkpoint": str(args.checkpoint),
                                         "split": args.split, "episodes": len(episodes),
                                         "tasks": rows}, indent=2) + "\n")
    return 0


def _numbers(pick: list[float], place: list[float]) -> dict:
    """One row's numbers: steps, and per head the median pixel error and the share (%)
    within each of WITHIN_PX."""
    def head(errors: list[float]) -> dict:
        e = np.asarray(errors)
        return {"median_px": round(float(np.median(e)), 2),
                **{f"within_{px}px": round(100 * float(np.mean(e <= px)), 1)
                   for px in WITHIN_PX}}
    return {"steps": len(pick), "pick": head(pick), "place": head(place)}


if __name__ == "__main__":
    raise SystemExit(main())
