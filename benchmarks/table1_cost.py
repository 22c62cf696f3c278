"""What Table I cost to make, from the files its run left: per method, training minutes
(its tuning trials, `results/tuning/<method>.json`, every sitting added) and evaluation
minutes (`results/table1/timings.tsv`, the wall seconds results/make_table1.sh wrote for
each stage), the episodes evaluated and their mean wall seconds (each run's
`timings.json`), then the whole table's CPU-hours on this machine and what the
evaluations would take on more cores.

Why a projection and not a measurement for more cores: the evaluations are independent
episodes, so their wall time divides by the workers as long as each has a core
(docs/ray.md, "What it costs": 1.72x from 1 to 2 local workers on 2 cores); training does
not divide that way (one model, one process). The projection is labelled as one.

    python benchmarks/table1_cost.py [--table1 results/table1] [--tuning results/tuning]
        [--cores 2] [--project 16]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path


def stage_seconds(timings_tsv: Path) -> dict[str, float]:
    """Wall seconds per stage label ("eval deng half", "tune deng", ...), every line of
    the same label added (a stage re-run after an interruption adds its sitting)."""
    seconds: dict[str, float] = defaultdict(float)
    if timings_tsv.is_file():
        for line in timings_tsv.read_text().splitlines():
            label, _, value = line.rpartition("\t")
            if label:
                seconds[label] += float(value)
    return dict(seconds)


def training_minutes(tuning: Path, method: str) -> tuple[float | None, float | None]:
    """(the chosen trial's training minutes, all trials' minutes), or (None, None)."""
    path = tuning / f"{method}.json"
    if not path.is_file():
        return None, None
    record = json.loads(path.read_text())
    trials = record["trials"]
    chosen = next((t for t in trials if t["name"] == record.get("chosen")), None)
    return (None if chosen is None else chosen["train_minutes"],
            round(sum(t["train_minutes"] for t in trials), 1))


def evaluated(table1: Path, method: str) -> tuple[int, float]:
    """(episodes evaluated, their summed wall seconds) over the method's run directories."""
    episodes, seconds = 0, 0.0
    for timings in sorted(table1.glob(f"{method}-*/timings.json")):
        data = json.loads(timings.read_text())
        episodes += int(data.get("episodes_timed", 0))
        seconds += float(data.get("episode_seconds_total", 0.0))
    return episodes, seconds


def methods_in(table1: Path, tuning: Path) -> list[str]:
    names = {p.name.split("-")[0] for p in table1.glob("*-*") if p.is_dir()}  # <m>-<task>-<split>
    names |= {p.stem for p in tuning.glob("*.json")}
    return sorted(names)


def report(table1: Path, tuning: Path, cores: int, project: int) -> str:
    stages = stage_seconds(table1 / "timings.tsv")
    lines = [f"| method | training min (chosen) | tuning min (all trials) | evaluation min "
             f"| episodes | s per episode | evaluation min at {project} cores (projected) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    total_wall = 0.0
    for method in methods_in(table1, tuning):
        chosen, trials = training_minutes(tuning, method)
        eval_wall = sum(s for label, s in stages.items() if label.startswith(f"eval {method} "))
        episodes, episode_seconds = evaluated(table1, method)
        total_wall += eval_wall + 60 * (trials or 0.0)
        per_episode = f"{episode_seconds / episodes:.1f}" if episodes else "--"
        projected = f"{eval_wall / 60 * cores / project:.1f}" if eval_wall else "--"
        lines.append(f"| {method} | {chosen if chosen is not None else '--'} "
                     f"| {trials if trials is not None else '--'} | {eval_wall / 60:.1f} "
                     f"| {episodes} | {per_episode} | {projected} |")
    demos = sum(s for label, s in stages.items() if label.startswith("demos "))
    total_wall += demos
    lines.append("")
    lines.append(f"Whole table: {total_wall / 3600:.1f} h wall on {cores} cores = "
                 f"{total_wall * cores / 3600:.1f} CPU-hours (the demonstrations' "
                 f"{demos / 60:.0f} min as timings.tsv holds them: a stage found in the "
                 "cache costs seconds).")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table1", type=Path, default=Path("results/table1"))
    parser.add_argument("--tuning", type=Path, default=Path("results/tuning"))
    parser.add_argument("--cores", type=int, default=2, help="the cores the run had")
    parser.add_argument("--project", type=int, default=16,
                        help="the cores to project the evaluations to")
    args = parser.parse_args()
    for name, value in (("--cores", args.cores), ("--project", args.project)):
        if value < 1:
            raise SystemExit(f"table1_cost: {name} {value}: give a positive number of cores")
    print(report(args.table1, args.tuning, args.cores, args.project))


if __name__ == "__main__":
    main()
