"""The BiFold paper's Table II image metrics of a trained checkpoint on demonstration steps:
AP at 5/10/20/50 px, KP-MSE (px) and the quantile of the demonstrated pixel in the
predicted map (baselines/common/image_metrics.py; docs/protocol.md, "Image metrics
(Table II)"), for one- and two-arm models (two arms: four maps, every arm's pick and place).

Why: the paper scores its bimanual models offline, on held-out demonstrations, before any
simulation; these numbers say whether a head localises at all, apart from whether the fold
then succeeds (Table III, `harness table --layout table3`).

The observations are the ones evaluation would give at those steps
(`harness.protocol.demo_observations.demo_observation`), so no simulator runs. The steps
are the checkpoint's validation episodes (`--split val`, the trainer's own split, the seed
and fraction from training.json), the episodes it trained on (`--split train`), or every
episode of `--dataset` (`--split all`: demonstrations generated apart, e.g. with other
seeds). The JSON goes to `image_metrics.json` in the checkpoint directory (or `--out`);
`harness table --layout table2 DIR...` reads it.

    python benchmarks/image_metrics.py runs/bifold-bimanual/checkpoint
    python benchmarks/image_metrics.py runs/deng-bimanual/checkpoint --split all \
        --dataset demos/bimanual-heldout
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from baselines.common.data import DemoTorchDataset
from baselines.common.image_metrics import (
    AP_THRESHOLDS_PX,
    ArmPrediction,
    HeadMap,
    Prediction,
    Truth,
    keypoint_scores,
    summarise,
)
from harness.data import DemoDataset
from harness.methods.registry import get_method
from harness.protocol.demo_observations import demo_observation

OUTPUT = "image_metrics.json"  # harness/report/table_bimanual.py IMAGE_METRICS
SPLITS = ("val", "train", "all")
FLOORS = ("random",)


def _training(checkpoint: Path) -> dict:
    path = checkpoint / "training.json"
    if not path.is_file():
        raise SystemExit(f"image_metrics: {checkpoint} has no training.json; give the "
                         "directory `harness train --out` wrote")
    return json.loads(path.read_text(encoding="utf-8"))


def _steps(dataset: DemoDataset, training: dict, split: str) -> dict[int, list[int]]:
    """Episode -> its training steps in the chosen split (the trainer's own samples)."""
    if split == "all" or not training:
        chosen = DemoTorchDataset(dataset, context_frames=0, split="train", val_fraction=0.0)
    else:
        chosen = DemoTorchDataset(dataset, context_frames=0, split=split,
                                  val_fraction=float(training["config"].get("val_fraction",
                                                                            0.0)),
                                  seed=int(training["seed"]))
    steps: dict[int, list[int]] = defaultdict(list)
    for _, episode, step in chosen.samples:
        steps[episode].append(step)
    return dict(steps)


def random_predictions(observations: list, arms: tuple[str, ...],
                       rng: np.random.Generator) -> list[Prediction]:
    """The `random` floor's predictions: harness/methods/random_policy.py's policy (the
    right arm acts, picking a uniform cloth pixel and placing at a uniform pixel) as maps
    of uniform noise, each read out at its argmax (the pick's over the cloth mask), so
    that its quantile is that of a map that knows nothing (50 % on average)."""
    predictions = []
    for observation in observations:
        mask = np.asarray(observation.mask, bool)
        prediction = {}
        for arm in arms:
            pick, place = rng.random(mask.shape), rng.random(mask.shape)
            on_cloth = np.where(mask, pick, -1.0) if mask.any() else pick
            row, col = np.unravel_index(int(np.argmax(on_cloth)), mask.shape)
            prow, pcol = np.unravel_index(int(np.argmax(place)), mask.shape)
            prediction[arm] = ArmPrediction(arm == "right",
                                            HeadMap((col + 0.5, row + 0.5), pick),
                                            HeadMap((pcol + 0.5, prow + 0.5), place))
        predictions.append(prediction)
    return predictions


def measure(checkpoint: Path | None, dataset_path: Path | None = None, split: str = "val",
            max_episodes: int | None = None, floor: str | None = None,
            seed: int = 0) -> dict:
    """The JSON `main` writes: the six metrics over every step, per task and per
    keypoint, and what they rest on. With `floor` ("random"), the floor's predictions on
    the same steps instead of the checkpoint's (no checkpoint: every episode of
    `dataset_path`)."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(SPLITS)}")
    if floor is not None and floor not in FLOORS:
        raise ValueError(f"unknown floor {floor!r}; valid floors: {', '.join(FLOORS)}")
    if checkpoint is None and (floor is None or dataset_path is None or split != "all"):
        raise ValueError("without a checkpoint, give --floor, --dataset and --split all")
    training = _training(checkpoint) if checkpoint is not None else {}
    dataset = DemoDataset(dataset_path or training["dataset"])
    if floor is None:
        method = get_method(training["method"])
        policy = method.load(checkpoint, seed=0)
        context_frames = method.context_frames

        def predict(observations: list, index: int) -> list[Prediction]:
            return policy.predictions(observations)
    else:
        arms = tuple(dataset.training_arms())
        context_frames = 0

        def predict(observations: list, index: int) -> list[Prediction]:
            return random_predictions(observations, arms,
                                      np.random.default_rng([seed, index]))
    steps = _steps(dataset, training, split)
    if not steps:
        raise ValueError(f"the {split} split of {dataset.path} has no training steps "
                         "(with --split val: the checkpoint's val_fraction is 0; try "
                         "--split train or --split all)")
    episodes = sorted(steps)
    if max_episodes is not None and max_episodes < len(episodes):
        # evenly spread, since a multi-task dataset stores its tasks one after another
        spread = np.linspace(0, len(episodes) - 1, max_episodes).round().astype(int)
        episodes = [episodes[i] for i in spread]
    by_task: dict[str, list] = defaultdict(list)
    image_size = None
    for index in episodes:
        episode = dataset.episode(index)
        observations = [demo_observation(episode, s, context_frames) for s in steps[index]]
        image_size = list(observations[0].depth.shape)
        for s, prediction in zip(steps[index], predict(observations, index), strict=True):
            demo = episode.steps[s]
            truth = Truth(tuple(bool(a) for a in demo.arm_active),
                          np.asarray(demo.arm_pick_px, float),
                          np.asarray(demo.arm_place_px, float))
            by_task[episode.task] += keypoint_scores(prediction, truth)
    every = [score for scores in by_task.values() for score in scores]
    by_key: dict[str, list] = defaultdict(list)
    for score in every:
        by_key[score.key].append(score)
    training_parameters = training.get("dataset_parameters") or {}
    return {
        "kind": "image_metrics", "method": floor or training["method"],
        "floor": floor is not None, "seed": seed if floor is not None else None,
        "method_preset": None if floor else training.get("method_preset"),
        "checkpoint": None if checkpoint is None else str(checkpoint),
        "dataset": str(dataset.path), "split": split,
        "demos_per_task": None if floor else training_parameters.get("episodes"),
        "episodes": len(episodes), "steps": sum(len(steps[e]) for e in episodes),
        "image_size": image_size, "ap_thresholds_px": list(AP_THRESHOLDS_PX),
        "metrics": summarise(every),
        "tasks": {task: summarise(by_task[task]) for task in sorted(by_task)},
        "keys": {key: summarise(by_key[key]) for key in sorted(by_key)},
    }


def _table(result: dict) -> str:
    names = [f"AP{t}" for t in result["ap_thresholds_px"]] + ["KP-MSE px", "Quantile %"]
    lines = ["| rows | keypoints | " + " | ".join(names) + " |",
             "|---|---:|" + "---:|" * len(names)]
    rows = {"all": result["metrics"], **result["tasks"], **result["keys"]}
    for name, row in rows.items():
        values = [row[f"ap_{t}"] for t in result["ap_thresholds_px"]]
        values += [row["kp_mse_px"], row["quantile"]]
        cells = ["n/a" if v is None else f"{v:.1f}" for v in values]
        lines.append(f"| {name} | {row['keypoints']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path, nargs="?", default=None,
                        help="a `harness train` output directory (optional with --floor)")
    parser.add_argument("--dataset", type=Path, default=None,
                        help="the demonstrations (default: the one training.json names)")
    parser.add_argument("--split", choices=SPLITS, default="val",
                        help="the checkpoint's validation episodes (default), its "
                             "trained-on ones, or every episode of --dataset")
    parser.add_argument("--max-episodes", type=int, default=None,
                        help="measure at most this many episodes (default: all)")
    parser.add_argument("--floor", default=None,
                        help="score the random floor (harness/methods/random_policy.py) "
                             "on the same steps instead of the checkpoint")
    parser.add_argument("--seed", type=int, default=0, help="the floor's random stream")
    parser.add_argument("--out", type=Path, default=None,
                        help=f"where the JSON goes (default: CHECKPOINT/{OUTPUT}, or "
                             f"CHECKPOINT/image_metrics-FLOOR.json with --floor)")
    args = parser.parse_args(argv)
    if args.max_episodes is not None and args.max_episodes < 1:
        parser.error(f"--max-episodes must be at least 1 (got {args.max_episodes})")
    try:
        result = measure(args.checkpoint, args.dataset, args.split, args.max_episodes,
                         args.floor, args.seed)
        if args.out is None and args.checkpoint is None:
            raise ValueError("without a checkpoint, give --out")
    except ValueError as err:
        print(f"image_metrics: {err}", file=sys.stderr)
        return 2
    name = OUTPUT if args.floor is None else f"image_metrics-{args.floor}.json"
    out = args.out or args.checkpoint / name
    out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"{result['method']} ({args.checkpoint or result['dataset']}): "
          f"{result['episodes']} {args.split} "
          f"episodes, {result['steps']} steps")
    print(_table(result))
    print(f"image metrics: {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
