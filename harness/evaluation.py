"""`harness eval`: the protocol of Deng et al. for one method on one task.

Per split and episode: the oracle reference rollout (cached, shared by all methods), then
the method's rollout, each in a fresh episode server whose method steps the policy in this
process answers (`harness.episode_servers`); per step error against the reference;
one appended JSON line per finished episode; an interrupted run resumes from the records.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

import harness
from harness.atomic_files import atomic_write
from harness.camera import Camera
from harness.counts import require_positive
from harness.episodes import RolloutResult, RolloutSpec
from harness.executors import Executor, get_executor
from harness.jsonvalues import parameters_digest
from harness.locks import exclusive_lock
from harness.methods.registry import get_method
from harness.metrics import SUCCESS_THRESHOLD_M, mask_iou, mean_vertex_distance, summarise_split
from harness.paths import writable_directory
from harness.records import (
    RecordsError,
    append_record,
    read_records,
    repair_torn_tail,
    write_json_atomic,
)
from harness.references import (
    Reference,
    load_reference,
    reference_from_rollout,
    reference_path,
    reference_spec,
    save_reference,
)
from harness.sim.config import get_preset
from harness.timings import append_timing, summarise_timings
from tasks.plan import EpisodePlan
from tasks.registry import PAPER_EPISODES_PER_SPLIT, TEST_SPLITS, get_task

EVAL_SPLITS = TEST_SPLITS
RECORDS = "records.jsonl"
SUMMARY = "summary.json"
RUN_CONFIG = "run.json"
RECORD_FORMAT = 2  # 2: every step scored with its mask IoU; the three rates
DEFAULT_EPISODES = PAPER_EPISODES_PER_SPLIT
LOCK = ".lock"
ERRORS = "errors"  # tracebacks of method errors, one file per episode


class MethodFailed(RuntimeError):
    """--fail-fast: the method raised; the message and notes carry its traceback."""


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
    fail_fast: bool = False  # stop at the first method error, with its traceback
    # where episodes run (harness/executors); not part of identity(): same bits anywhere
    executor: str = "local"
    ray_address: str | None = None

    def __post_init__(self) -> None:
        require_positive(episodes=self.episodes, workers=self.workers)

    def run_id(self) -> str:
        """Digest of `identity()`, stamped on every record this run appends."""
        return parameters_digest(self.identity())[:16]

    def identity(self) -> dict:
        """What makes two runs the same run (resuming into another one is refused).

        The preset's physics (`SimConfig.key()`) is part of it, not only its name: records
        made before a physics change must not be resumed or re-summarised as the new
        physics' (docs/simulator.md, "Cache keys of later fields").
        """
        return {
            "record_format": RECORD_FORMAT,
            "method": self.method, "task": self.task, "splits": list(self.splits),
            "episodes": self.episodes, "seed": self.seed, "sim_preset": self.sim_preset,
            "sim_config": get_preset(self.sim_preset).key(),
            "camera": self.camera.to_dict(), "checkpoint": self.checkpoint,
            "method_config": self.method_config, "threshold_m": self.threshold_m,
        }


def validate_splits(splits: Iterable[str]) -> tuple[str, ...]:
    chosen = tuple(splits)
    for split in chosen:
        if split not in EVAL_SPLITS:
            raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(EVAL_SPLITS)}")
    return chosen


def not_applicable_splits(config: EvalConfig) -> dict[str, str]:
    """The asked-for splits the method declares it cannot be evaluated on, with why
    (`Method.not_applicable_splits`): no episode of them is run, and the summary says so."""
    declared = get_method(config.method).not_applicable_splits
    return {split: declared[split] for split in config.splits if split in declared}


def scored_splits(config: EvalConfig) -> tuple[str, ...]:
    """The asked-for splits whose episodes are run and scored."""
    skipped = not_applicable_splits(config)
    return tuple(split for split in config.splits if split not in skipped)


def episode_plans(config: EvalConfig) -> list[EpisodePlan]:
    task = get_task(config.task)
    return [task.plan(split, config.seed + e) for split in scored_splits(config)
            for e in range(config.episodes)]


def _spec(config: EvalConfig, plan: EpisodePlan, subgoals=()) -> RolloutSpec:
    return RolloutSpec(plan=plan, method=config.method, checkpoint=config.checkpoint,
                       method_config=config.method_config, sim_preset=config.sim_preset,
                       camera=config.camera, state_cache=str(config.cache_dir / "states"),
                       subgoals=tuple(subgoals),
                       context_frames=get_method(config.method).context_frames)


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
    if result.method_error is not None:  # its unfinished steps have no outcome: failures
        record.update(status="method_error", error_type=result.method_error.type,
                      error_message=result.method_error.message)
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
            "repaired_steps": None if outcome is None else outcome.repaired_steps,
        })
        if outcome is not None and outcome.failure is not None:  # refused, never executed
            record["steps"][-1].update(success=False, failure=outcome.failure,
                                       failure_detail=outcome.failure_detail)
    return record


def _ensure_run_config(config: EvalConfig) -> None:
    """Write run.json, or prove the stored one is this run's; records without it are
    refused, because nothing then says which parameters produced them."""
    path = config.out / RUN_CONFIG
    identity = config.identity()
    if path.exists():
        try:
            stored = json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise ValueError(f"{path} is not readable JSON ({err}); choose another --out "
                             "or delete it") from err
        if not isinstance(stored, dict):
            raise ValueError(f"{path} is not a run description; choose another --out or "
                             "delete it")
        if stored != identity:
            changed = sorted(k for k in identity if stored.get(k) != identity[k])
            raise ValueError(f"{config.out} holds a run with other parameters "
                             f"({', '.join(changed)}); choose another --out or delete it")
    else:
        records = config.out / RECORDS
        if records.exists() and records.stat().st_size > 0:
            raise ValueError(f"{records} has no {RUN_CONFIG} beside it, so the parameters "
                             "of its records cannot be proven; choose another --out or "
                             "delete it")
        write_json_atomic(path, identity)


def _run_records(config: EvalConfig, path: Path) -> list[dict]:
    """The records of `path`, each checked to belong to this run and to one of its
    episodes (RecordsError otherwise)."""
    episodes = set(range(config.episodes))
    run_id = config.run_id()
    records = read_records(path)
    for number, record in enumerate(records, start=1):
        where = f"{path} line {number}"
        if record.get("run") != run_id:
            raise RecordsError(f"{where} was written by another run (run "
                               f"{record.get('run')!r}, this one {run_id!r}); choose "
                               "another --out or delete it")
        if (record["split"] not in config.splits or record["episode"] not in episodes
                or record.get("seed") != config.seed + record["episode"]):
            raise RecordsError(f"{where} is episode {record['split']}/{record['episode']}, "
                               "which this run does not have")
    return records


def _save_traceback(config: EvalConfig, plan: EpisodePlan, episode: int,
                    result: RolloutResult) -> None:
    error = result.method_error
    assert error is not None
    step = "setup" if error.step_index is None else f"step {error.step_index}"
    text = (f"{config.method} on {config.task} {plan.split} episode {episode} "
            f"(seed {plan.seed}), {step}:\n{error.traceback}")
    with atomic_write(config.out / ERRORS / f"{plan.split}-{episode}.txt") as handle:
        handle.write(text.encode("utf-8"))


def _check_method_config(config: EvalConfig) -> None:
    """Build the policy once here, so a bad --method-config is one line before any work
    (inside the episodes the same exception would be recorded as a method error)."""
    if config.checkpoint is None:
        method = get_method(config.method)
        if config.fail_fast:
            method.build(dict(config.method_config), seed=config.seed)
            return
        try:
            method.build(dict(config.method_config), seed=config.seed)
        except Exception as err:
            raise ValueError(f"method {config.method!r} refused its config "
                             f"{json.dumps(config.method_config)}: {type(err).__name__}: "
                             f"{' '.join(str(err).split())}") from err


def _references(config: EvalConfig, plans: list[EpisodePlan],
                executor: Executor) -> Iterator[tuple[int, Reference]]:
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
    for j, result in executor.rollouts([s for _, s in missing], config.workers):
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
    summary = {
        "method": config.method,
        "method_description": method.description,
        "task": config.task,
        "seed": config.seed,
        "episode_seeds": [config.seed + e for e in range(config.episodes)],
        "sim_preset": config.sim_preset,
        "sim_config": get_preset(config.sim_preset).key(),
        "camera": config.camera.to_dict(),
        "threshold_m": config.threshold_m,
        "checkpoint": config.checkpoint,
        "training": _training(config.checkpoint),
        "splits": {split: _split_summary([r for r in records if r["split"] == split])
                   for split in scored_splits(config)},
        "versions": {"fold_harness": harness.__version__, "python": platform.python_version(),
                     "pybullet_api": _pybullet_api_version()},
    }
    skipped = not_applicable_splits(config)
    if skipped:  # only then: the summaries of every other method keep their bytes
        summary["not_applicable_splits"] = skipped
    return summary


def _training(checkpoint: str | None) -> dict | None:
    """What the checkpoint was trained on (its training.json, written by `harness train`):
    tables put a learner's numbers under its number of demonstrations per task."""
    if checkpoint is None:
        return None
    path = Path(checkpoint) / "training.json"
    try:
        stored = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {"demos_per_task": None, "tasks": None, "note": f"no readable {path}"}
    parameters = stored.get("dataset_parameters") or {}
    return {"demos_per_task": parameters.get("episodes"), "tasks": parameters.get("tasks"),
            "method_preset": stored.get("method_preset"), "config": stored.get("config"),
            "dataset": stored.get("dataset")}


def _split_summary(records: list[dict]) -> dict:
    """The metric's summary of a split, plus what the protocol refused or lost to errors."""
    return {
        **summarise_split(records),
        "method_error_episodes": sum(1 for r in records if r["status"] == "method_error"),
        "refused_steps": sum(1 for r in records for s in r["steps"]
                             if s["method_acts"] and s.get("failure")),
    }


def method_errors(summary: dict) -> int:
    """Episodes of a summary that ended in a method error."""
    return sum(stats.get("method_error_episodes", 0) for stats in summary["splits"].values())


def _pybullet_api_version() -> int:
    from harness.sim.quiet_pybullet import pybullet

    return int(pybullet.getAPIVersion())


def evaluate(config: EvalConfig) -> dict:
    """Run (or resume) the evaluation and write `summary.json`; returns the summary."""
    get_task(config.task)
    get_method(config.method)
    validate_splits(config.splits)
    get_preset(config.sim_preset)
    writable_directory(config.out, "--out")
    writable_directory(config.cache_dir, "the cache")
    _check_method_config(config)
    executor = get_executor(config.executor, config.ray_address)
    with exclusive_lock(config.out / LOCK, str(config.out)):
        _ensure_run_config(config)
        records_path = config.out / RECORDS
        if repair_torn_tail(records_path):
            print(f"harness: {records_path} ended in a torn record (a killed run); it was "
                  "cut off and that episode is run again", file=sys.stderr)
        finished = {(r["split"], r["episode"]) for r in _run_records(config, records_path)}
        plans = episode_plans(config)
        todo = [p for p in plans if (p.split, p.seed - config.seed) not in finished]
        invocation: dict[str, float] = {}
        if todo:
            _run_episodes(config, plans, todo, records_path, invocation, executor)
        summary = summarise(config, _run_records(config, records_path))
        write_json_atomic(config.out / SUMMARY, summary)
        summarise_timings(config.out, invocation)
    return summary


def _run_episodes(config: EvalConfig, plans: list[EpisodePlan], todo: list[EpisodePlan],
                  records_path: Path, invocation: dict[str, float],
                  executor: Executor) -> None:
    """Run `todo`, appending each episode's record (and its seconds, harness/timings.py);
    `invocation` receives this call's wall seconds for references and for episodes."""
    t0 = time.monotonic()
    references = dict(_references(config, todo, executor))
    invocation["references_seconds"] = time.monotonic() - t0
    specs = [_spec(config, p, references[k].depth_after) for k, p in enumerate(todo)]
    bar = tqdm(total=len(plans), initial=len(plans) - len(todo), unit="ep",
               desc=f"{config.method} on {config.task}", disable=not config.progress)
    run_id = config.run_id()
    served = executor.episodes(specs, config.workers, method=config.method,
                               checkpoint=config.checkpoint, config=config.method_config,
                               seed=config.seed)
    for k, result in served:
        plan = todo[k]
        episode = plan.seed - config.seed
        if result.method_error is not None:
            if config.fail_fast:
                error = result.method_error
                failed = MethodFailed(f"{config.method} raised {error.type}: {error.message} "
                                      f"({plan.split} episode {episode}; --fail-fast)")
                if hasattr(failed, "add_note"):  # Python >= 3.11
                    failed.add_note(f"the method's traceback:\n{error.traceback}")
                raise failed
            _save_traceback(config, plan, episode, result)
        record = score_episode(plan, episode, result, references[k], config.threshold_m)
        append_record(records_path, {**record, "run": run_id})
        if result.episode_seconds is not None:
            append_timing(config.out, plan.split, episode, run_id, result.episode_seconds,
                          result.act_seconds)
        bar.update()
    bar.close()
    invocation["episodes_seconds"] = time.monotonic() - t0 - invocation["references_seconds"]
