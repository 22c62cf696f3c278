"""The tuning budget of a `small` preset: the recipe and at most 3 other configurations,
each trained on the same demonstrations and judged on the episodes its training held out.

Why: a benchmark is only as fair as the chance each method was given. Every `small` preset
trains with one recipe (README.md, "How the `small` presets are trained") and may try at
most `MAX_EXTRA_TRIALS` configurations beyond it. The pick is made on held-out
demonstrations (benchmarks/heldout_accuracy.py: the trainer's own validation episodes,
none trained on), never on evaluation episodes, by `score`: the mean of the shares of
picks and places within 4 and 8 px over every held-out step.

Each trial trains with `harness train` (resumable: a killed trial continues from its last
epoch) into `--work`, and is measured once it is trained; finished trials are kept in
`--out/<method>.json` and not run again. `--table` prints every method's trials as the
Markdown table of results/README.md, "Tuning the `small` presets".

    python benchmarks/tune_small.py --method bifold --dataset DIR \\
        --trial fusion4='{"fusion_layers": 4}'
    python benchmarks/tune_small.py --table
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

MAX_EXTRA_TRIALS = 3
RECIPE = "recipe"
THRESHOLDS_PX = (4, 8)
ROOT = Path(__file__).resolve().parent.parent


def score(heldout: dict) -> float:
    """Mean of pick and place within 4 and 8 px (%) over every held-out step."""
    row = heldout["tasks"]["all"]
    return round(sum(row[head][f"within_{px}px"] for head in ("pick", "place")
                     for px in THRESHOLDS_PX) / 4, 2)


def _parse_trial(text: str) -> tuple[str, dict]:
    name, sep, overrides = text.partition("=")
    if not sep or not name or name == RECIPE:
        raise SystemExit(f"tune_small: --trial {text!r}: give NAME='{{json}}' with a name "
                         f"other than {RECIPE!r}")
    try:
        value = json.loads(overrides)
    except json.JSONDecodeError as err:
        raise SystemExit(f"tune_small: --trial {name}: not JSON ({err})") from None
    if not isinstance(value, dict) or not value:
        raise SystemExit(f"tune_small: --trial {name}: give a non-empty JSON object")
    return name, value


def _run(args: list[str]) -> None:
    print("+", " ".join(args), flush=True)
    subprocess.run(args, check=True, cwd=ROOT)


def _trial(method: str, name: str, overrides: dict, dataset: Path, work: Path,
           seed: int, device: str, preset: str, base: dict) -> dict:
    checkpoint = work / method / name
    _run([sys.executable, "-m", "harness.cli", "train", "--method", method,
          "--method-preset", preset, "--method-config", json.dumps({**base, **overrides}),
          "--dataset", str(dataset), "--out", str(checkpoint), "--seed", str(seed),
          "--device", device])
    heldout_file = checkpoint / "heldout_accuracy.json"
    _run([sys.executable, "benchmarks/heldout_accuracy.py", str(checkpoint),
          "--json", str(heldout_file)])
    heldout = json.loads(heldout_file.read_text())
    timing = json.loads((checkpoint / "training_timing.json").read_text())
    # relative to --work, so that the committed record names no machine's directory
    return {"name": name, "overrides": overrides,
            "checkpoint": str(checkpoint.relative_to(work)),
            "train_minutes": round(timing["train_seconds"] / 60, 1),
            "heldout": heldout["tasks"], "heldout_episodes": heldout["episodes"],
            "score": score(heldout)}


def tune(method: str, dataset: Path, trials: list[tuple[str, dict]], work: Path, out: Path,
         seed: int, device: str, preset: str = "small", base: dict | None = None) -> dict:
    record_path = out / f"{method}.json"
    record = (json.loads(record_path.read_text()) if record_path.exists()
              else {"method": method, "dataset": str(dataset.name), "preset": preset,
                    "base": base or {}, "trials": []})
    if record["dataset"] != dataset.name:
        raise SystemExit(f"tune_small: {record_path} holds trials on {record['dataset']}, "
                         f"not {dataset.name}; move it away to tune on another dataset")
    if (record.get("preset"), record.get("base")) != (preset, base or {}):
        raise SystemExit(f"tune_small: {record_path} holds trials of preset "
                         f"{record.get('preset')} with {record.get('base')}, not {preset} "
                         f"with {base or {}}; move it away to tune another way")
    done = {t["name"]: t for t in record["trials"]}
    planned = [(RECIPE, {}), *trials]
    extra = {n for n in done if n != RECIPE} | {n for n, _ in trials}
    if len(extra) > MAX_EXTRA_TRIALS:
        raise SystemExit(f"tune_small: {method} would try {len(extra)} configurations beyond "
                         f"the recipe ({', '.join(sorted(extra))}); the budget is "
                         f"{MAX_EXTRA_TRIALS}")
    for name, overrides in planned:
        if name in done:
            if done[name]["overrides"] != overrides:
                raise SystemExit(f"tune_small: trial {name} was run with "
                                 f"{done[name]['overrides']}, not {overrides}")
            continue
        done[name] = _trial(method, name, overrides, dataset, work, seed, device, preset,
                            base or {})
        record["trials"] = list(done.values())
        _choose(record)
        out.mkdir(parents=True, exist_ok=True)
        record_path.write_text(json.dumps(record, indent=2) + "\n")
    return record


def _choose(record: dict) -> None:
    """The best score; a tie goes to the recipe, then to the earlier trial."""
    best = max(record["trials"], key=lambda t: (t["score"], t["name"] == RECIPE))
    record["chosen"] = best["name"]


def table(out: Path) -> str:
    lines = ["| method | configuration | train min | pick <=4 / <=8 px % | place <=4 / <=8 px % "
             "| score | chosen |", "|---|---|---:|---:|---:|---:|---|"]
    for path in sorted(out.glob("*.json")):
        record = json.loads(path.read_text())
        for t in record["trials"]:
            row = t["heldout"]["all"]
            changes = ", ".join(f"`{k}` {v}" for k, v in t["overrides"].items()) or "the recipe"
            lines.append(
                f"| {record['method']} | {changes} | {t['train_minutes']} "
                f"| {row['pick']['within_4px']} / {row['pick']['within_8px']} "
                f"| {row['place']['within_4px']} / {row['place']['within_8px']} "
                f"| {t['score']} | {'yes' if t['name'] == record.get('chosen') else ''} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", help="a learned method (harness list)")
    parser.add_argument("--dataset", type=Path, help="the demonstrations, from harness demos")
    parser.add_argument("--trial", action="append", default=[], metavar="NAME=JSON",
                        help=f"a configuration beyond the recipe (at most {MAX_EXTRA_TRIALS})")
    parser.add_argument("--work", type=Path, default=Path(".cache/fold-harness/tuning"),
                        help="where the trials' checkpoints go")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "tuning",
                        help="where each method's trials are recorded")
    parser.add_argument("--method-preset", default="small",
                        help="the preset every trial starts from (tiny: the tests)")
    parser.add_argument("--method-config", default="{}", metavar="JSON",
                        help="options every trial shares, under its own")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--device", default="cpu", choices=("cpu", "cuda", "auto"))
    parser.add_argument("--table", action="store_true",
                        help="print every recorded method's trials and stop")
    args = parser.parse_args(argv)
    if args.table:
        print(table(args.out))
        return 0
    if args.method is None or args.dataset is None:
        parser.error("--method and --dataset are needed (or --table)")
    trials = [_parse_trial(t) for t in args.trial]
    record = tune(args.method, args.dataset.resolve(), trials, args.work.resolve(), args.out,
                  args.seed, args.device, args.method_preset, json.loads(args.method_config))
    print(f"{args.method}: chose {record['chosen']}")
    print(table(args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
