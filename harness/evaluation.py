"""`harness eval`: the protocol of Deng et al. for one method on one task.

Per split and episode: the oracle reference rollout (cached, shared by all methods), then
the method's rollout, each in a fresh process; per step error against the reference;
one appended JSON line per finished episode; an interrupted run resumes from the records.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

from tqdm import tqdm

import harness
from harness.episodes import RolloutResult, RolloutSpec, rollout
from harness.methods.registry import get_method
from harness.metrics import SUCCESS_THRESHOLD_M, mask_iou, mean_vertex_distance, summarise_split
from harness.records import append_record, read_records, write_json_atomic
from harness.references import (
    Reference,
    load_reference,
    reference_from_rollout,
    reference_path,
    reference_spec,
    save_reference,
)
from harness.sim.camera import Camera
from harness.sim.config import get_preset
from harness.sim.isolation import isolated_map
from tasks.plan import EpisodePlan
from tasks.registry import PAPER_EPISODES_PER_SPLIT, TEST_SPLITS, get_task

EVAL_SPLITS = TEST_SPLITS
RECORDS = "records.jsonl"
SUMMARY = "summary.json"
RUN_CONFIG = "run.json"
RECORD_FORMAT = 2  # 2: every step scored with its mask IoU; the three rates
DEFAULT_EPISODES = PAPER_EPISODES_PER_SPLIT


@dataclass(frozen=True)
class EvalConfig:
    method: str
    task: str
    out: Path
    splits: tuple[str, ...] = EVAL_SPLITS
    episodes: int = DEFAULT_EPISODES
    seed: int = 0
    sim_preset: str = "default"
    camera: Camera = field(default_factory=Camera)
    checkpoint: str | None = None
    method_config: dict = field(default_factory=dict)
    workers: int = 1
    cache_dir: Path = Path(".cache/fold-harness")
    threshold_m: float = SUCCESS_THRESHOLD_M
    progress: bool = True

    def identity(self) -> dict:
        """What makes two runs the same run (resuming into another one is refused)."""
        return {
            "record_format": RECORD_FORMAT,
            "method": self.method, "task": self.task, "splits": list(self.splits),
            "episodes": self.episodes, "seed": self.seed, "sim_preset": self.sim_preset,
            "camera": self.camera.to_dict(), "checkpoint": self.checkpoint,
            "method_config": self.method_config, "threshold_m": self.threshold_m,
        }


def validate_splits(splits: Iterable[str]) -> tuple[str, ...]:
    chosen = tuple(splits)
    for split in chosen:
        if split not in EVAL_SPLITS:
            raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(EVAL_SPLITS)}")
    return chosen


def episode_plans(config: EvalConfig) -> list[EpisodePlan]:
    task = get_task(config.task)
    return [task.plan(split, config.seed + e) for split in config.splits
            for e in range(config.episodes)]


def _spec(config: EvalConfig, plan: EpisodePlan, subgoals=()) -> RolloutSpec:
    return RolloutSpec(plan=plan, method=config.method, checkpoint=config.checkpoint,
                       method_config=config.method_config, sim_preset=config.sim_preset,
                       camera=config.camera, state_cache=str(config.cache_dir / "states"),
                       subgoals=tuple(subgoals))


def score_episode(plan: EpisodePlan, episode: int, result: RolloutResult,
                  reference: Reference, threshold_m: float) -> dict:
    """The JSON record of one finished episode."""
    record = {"split": plan.split, "episode": episode, "seed": plan.seed,
              "subtask": plan.subtask, "status": "ok", "steps": []}
    if reference.diverged:
        record.update(status="reference_diverged", detail=reference.diverged)
        return record
    if result.diverged:
        record.update(status="diverged", detail=result.diverged)
    done = {s.index: s for s in result.steps}
    for i, step in enumerate(plan.steps):
        outcome = done.get(step.index)
        error = None if outcome is None else mean_vertex_distance(
            outcome.positions_after, reference.positions_after[i])
        iou = None
        if outcome is not None and outcome.mask_after is not None \
                and reference.mask_after is not None:
            iou = mask_iou(outcome.mask_after, reference.mask_after[i])
        record["steps"].append({
            "index": step.index, "method_acts": step.method_acts,
            "instruction": step.instruction, "subtask": step.subtask,
            "error_m": error, "success": error is not None and error < threshold_m,
            "mask_iou": iou,
            "grasped_vertices": None if outcome is None else outcome.grasped,
        })
    return record


def _ensure_run_config(config: EvalConfig) -> None:
    path = config.out / RUN_CONFIG
    identity = config.identity()
    if path.exists():

        stored = json.loads(path.read_text())
        if stored != identity:
            changed = sorted(k for k in identity if stored.get(k) != identity[k])
            raise ValueError(f"{config.out} holds a run with other parameters "
                             f"({', '.join(changed)}); choose another --out or delete it")
    else:
        write_json_atomic(path, identity)


def _references(config: EvalConfig, plans: list[EpisodePlan]) -> Iterator[tuple[int, Reference]]:
    """Cached references first; the missing ones computed in parallel and cached."""
    missing = []
    for i, plan in enumerate(plans):
        spec = reference_spec(_spec(config, plan))
        cached = load_reference(reference_path(config.cache_dir, spec))
        if cached is None:
            missing.append((i, spec))
        else:
            yield i, cached
    bar = tqdm(total=len(missing), desc=f"oracle references ({config.task})",
               disable=not config.progress or not missing, unit="ep")
    for j, result in isolated_map(rollout, [s for _, s in missing], workers=config.workers):
        i, spec = missing[j]
        reference = reference_from_rollout(result)
        save_reference(reference_path(config.cache_dir, spec), reference)
        bar.update()
        yield i, reference
    bar.close()


def summarise(config: EvalConfig, records: list[dict]) -> dict:
    unique = {(r["split"], r["episode"]): r for r in reversed(records)}  # first record wins
    records = sorted(unique.values(),
                     key=lambda r: (config.splits.index(r["split"]), r["episode"]))
    method = get_method(config.method)
    return {
        "method": config.method,
        "method_description": method.description,
        "task": config.task,
        "seed": config.seed,
        "episode_seeds": [config.seed + e for e in range(config.episodes)],
        "sim_preset": config.sim_preset,
        "sim_config": asdict(get_preset(config.sim_preset)),
        "camera": config.camera.to_dict(),
        "threshold_m": config.threshold_m,
        "checkpoint": config.checkpoint,
        "splits": {split: summarise_split([r for r in records if r["split"] == split])
                   for split in config.splits},
        "versions": {"fold_harness": harness.__version__, "python": platform.python_version(),
                     "pybullet_api": _pybullet_api_version()},
    }


def _pybullet_api_version() -> int:
    from harness.sim.quiet_pybullet import pybullet

    return int(pybullet.getAPIVersion())


def evaluate(config: EvalConfig) -> dict:
    """Run (or resume) the evaluation and write `summary.json`; returns the summary."""
    get_task(config.task)
    get_method(config.method)
    validate_splits(config.splits)
    get_preset(config.sim_preset)
    config.out.mkdir(parents=True, exist_ok=True)
    _ensure_run_config(config)
    records_path = config.out / RECORDS
    finished = {(r["split"], r["episode"]) for r in read_records(records_path)}
    plans = episode_plans(config)
    todo = [p for p in plans if (p.split, p.seed - config.seed) not in finished]
    if todo:
        references = dict(_references(config, todo))
        specs = [_spec(config, p, references[k].depth_after) for k, p in enumerate(todo)]
        bar = tqdm(total=len(plans), initial=len(plans) - len(todo), unit="ep",
                   desc=f"{config.method} on {config.task}", disable=not config.progress)
        for k, result in isolated_map(rollout, specs, workers=config.workers):
            plan = todo[k]
            append_record(records_path, score_episode(plan, plan.seed - config.seed, result,
                                                      references[k], config.threshold_m))
            bar.update()
        bar.close()
    summary = summarise(config, read_records(records_path))
    write_json_atomic(config.out / SUMMARY, summary)
    return summary
