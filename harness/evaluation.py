"""`harness eval`: the protocol of Deng et al. for one method on one task.

Per split and episode: the oracle reference rollout (cached, shared by all methods), then
the method's rollout, each in a fresh episode server whose method steps the policy in this
process answers (`harness.executors.episode_servers`); per step error against the reference;
one appended JSON line per finished episode; an interrupted run resumes from the records.
"""

from __future__ import annotations

import functools
import json
import platform
import sys
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

import harness
from harness.camera import Camera
from harness.data.manifest import file_digest
from harness.executors import Executor, get_executor
from harness.methods.base import Method, declared_subgoals
from harness.methods.config import resolve_config
from harness.methods.extras import learning_extra_line, missing_learning_module
from harness.methods.registry import get_method
from harness.methods.release import is_release, weights_digest
from harness.protocol.episodes import (
    RolloutResult,
    RolloutSpec,
    make_policy,
    takes_weights_file,
)
from harness.protocol.metrics import (
    SUCCESS_THRESHOLD_M,
    mask_iou,
    mean_vertex_distance,
    step_success,
    success_rule,
    summarise_split,
)
from harness.protocol.records import (
    RecordsError,
    append_record,
    read_records,
    repair_torn_tail,
    write_json_atomic,
)
from harness.protocol.references import (
    Reference,
    load_reference,
    reference_from_rollout,
    reference_path,
    reference_spec,
    save_reference,
)
from harness.protocol.revisions import generator_revision_fields
from harness.protocol.timings import append_timing, summarise_timings
from harness.sim.config import get_preset
from harness.util.atomic_files import atomic_write
from harness.util.counts import require_at_most, require_positive, require_seed
from harness.util.jsonvalues import parameters_digest
from harness.util.locks import exclusive_lock
from harness.util.paths import writable_directory
from tasks.plan import EpisodePlan
from tasks.registry import PAPER_EPISODES_PER_SPLIT, TEST_SPLITS, get_task

EVAL_SPLITS = TEST_SPLITS
RECORDS = "records.jsonl"
SUMMARY = "summary.json"
RUN_CONFIG = "run.json"
RECORD_FORMAT = 2  # 2: every step scored with its mask IoU; the three rates
DEFAULT_EPISODES = PAPER_EPISODES_PER_SPLIT
# Episodes per split: 200 times the paper's 50, and a bound on what is planned before the
# first episode runs (a mistyped 100000000 took 8 GB in plans)
MAX_EPISODES = 10_000
# how many episodes' references are held at once: their subgoal frames are ~0.2 MB a step,
# so memory stays flat however many episodes a run has
EPISODE_CHUNK = 64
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
    # evaluate a learned method with no checkpoint, its untrained weights (smoke tests
    # only): refused otherwise, and the summary says "untrained"
    allow_untrained: bool = False

    def __post_init__(self) -> None:
        require_positive(episodes=self.episodes, workers=self.workers)
        require_at_most(MAX_EPISODES, episodes=self.episodes)
        require_seed(self.seed)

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
            **generator_revision_fields(),  # plans and oracle (the simulator's: sim_config)
            # only for a weights file or a release, so that every other run keeps its
            # identity: the weights' bytes (a file records nothing of what it holds; a
            # release re-exported with other weights at the same path is another run)
            **weights_file_fields(self.checkpoint),
        }


def validate_splits(splits: Iterable[str]) -> tuple[str, ...]:
    """The splits, each once; a one-line ValueError for none, an unknown one or a repeat
    (`--split si,si` would run every episode twice)."""
    chosen = tuple(splits)
    valid = ", ".join(EVAL_SPLITS)
    if not chosen:
        raise ValueError(f"--split names no split; valid splits: {valid}")
    for split in chosen:
        if split not in EVAL_SPLITS:
            raise ValueError(f"unknown split {split!r}; valid splits: {valid}")
        if chosen.count(split) > 1:
            raise ValueError(f"--split names {split!r} twice ({','.join(chosen)}); give each "
                             f"split once (valid splits: {valid})")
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
    """The episode's spec; `subgoals` (the reference's frames) reach only a method that
    declares them (`Method.subgoal_frames`): on `ut` they show the held-out fold."""
    method = get_method(config.method)
    return RolloutSpec(plan=plan, method=config.method, checkpoint=config.checkpoint,
                       method_config=config.method_config, sim_preset=config.sim_preset,
                       camera=config.camera, state_cache=str(config.cache_dir / "states"),
                       subgoals=declared_subgoals(method, subgoals),
                       context_frames=method.context_frames)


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
        rule = success_rule(step)
        record["steps"].append({
            "index": step.index, "method_acts": step.method_acts,
            "instruction": step.instruction, "subtask": step.subtask,
            "error_m": error, "success": step_success(rule, error, iou, threshold_m),
            "mask_iou": iou,
            "grasped_vertices": None if outcome is None else outcome.grasped,
            "repaired_steps": None if outcome is None else outcome.repaired_steps,
        })
        if rule != "error":  # only then: unimanual records keep their bytes
            record["steps"][-1]["success_rule"] = rule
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


def takes_checkpoint(method: Method) -> bool:
    """A method loads a checkpoint when it trains or overrides `Method.load`; a scripted
    one's load only rebuilds its config, so a --checkpoint would be recorded, not used."""
    return method.needs_training or type(method).load is not Method.load


def untrained(config: EvalConfig) -> bool:
    """A learned method evaluated without a checkpoint: its randomly initialised weights."""
    return config.checkpoint is None and get_method(config.method).needs_training


def _check_method(config: EvalConfig) -> None:
    """Before any work, one line for a method this run cannot make as asked: a learned
    method with no checkpoint (unless `allow_untrained`), a checkpoint that is missing, does
    not load or is given to a method that loads none, a bad --method-config (inside the
    episodes the same exception would be recorded as a method error in every episode)."""
    method = get_method(config.method)
    name = config.method
    if config.checkpoint is None:
        if untrained(config) and not config.allow_untrained:
            raise ValueError(
                f"method {name!r} needs training and no --checkpoint was given: train it "
                f"first (`harness train --method {name} --task all --out DIR`, then "
                f"--checkpoint DIR; or `harness run`), or pass --allow-untrained for a smoke "
                "test of its untrained weights")
        make, what = (lambda: _check_config(method, config),
                      f"refused its config {json.dumps(config.method_config)}")
    else:
        if not takes_checkpoint(method):
            raise ValueError(f"method {name!r} is scripted and loads no checkpoint; drop "
                             f"--checkpoint {config.checkpoint}")
        path = Path(config.checkpoint)
        if path.is_file() and not takes_weights_file(method):
            raise ValueError(f"--checkpoint {path} is a file, and method {name!r} converts "
                             "no official weights; give the directory that "
                             f"`harness train --method {name}` wrote")
        if not path.exists():
            raise ValueError(f"--checkpoint {path} does not exist; give the directory that "
                             f"`harness train --method {name}` wrote, or a state_dict file "
                             "saved by the method's official code")
        make, what = (lambda: make_policy(method, path, config.method_config, config.seed),
                      f"could not load --checkpoint {path}")
    if config.fail_fast:
        make()
        return
    try:
        make()
    except Exception as err:
        if (module := missing_learning_module(err)) is not None:
            raise ValueError(learning_extra_line(name, module)) from err
        raise ValueError(f"method {name!r} {what}: {type(err).__name__}: "
                         f"{' '.join(str(err).split())}") from err


def _check_config(method: Method, config: EvalConfig) -> None:
    """A learned method's config is checked by its config class (harness/methods/config.py:
    the keys, and the values its `__post_init__` checks), without building a model only to
    discard it; any other method is built, since its `build` is where its config is read.
    Keys are checked first for every method, so a key given to a method that declares no
    config_class is refused here too, not passed to it unchecked."""
    resolve_config(method, None, config.method_config)
    if method.needs_training and method.config_class is not None:
        return
    make_policy(method, None, config.method_config, config.seed)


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
    if untrained(config):  # likewise: tables mark such a run and never rank it
        summary["untrained"] = True
    return summary


def weights_file_fields(checkpoint: str | None) -> dict:
    """{"checkpoint_sha256": ...} for a weights file given as --checkpoint, or for a
    release (the SHA-256 of its weights file, harness/methods/release.py), else {}."""
    if checkpoint is not None and is_release(checkpoint):
        return {"checkpoint_sha256": weights_digest(checkpoint)}
    if checkpoint is None or not Path(checkpoint).is_file():
        return {}
    stat = Path(checkpoint).stat()
    return {"checkpoint_sha256": _file_sha256(str(Path(checkpoint).resolve()), stat.st_size,
                                              stat.st_mtime_ns)}


@functools.lru_cache(maxsize=8)
def _file_sha256(path: str, size: int, mtime_ns: int) -> str:
    """A weights file's digest, read once per (path, size, mtime): identity() is asked for
    every record, and official weights run to hundreds of megabytes."""
    return file_digest(Path(path))


def _training(checkpoint: str | None) -> dict | None:
    """What the checkpoint was trained on (its training.json, written by `harness train`):
    tables put a learner's numbers under its number of demonstrations per task."""
    if checkpoint is None:
        return None
    if Path(checkpoint).is_file():
        return {"demos_per_task": None, "tasks": None,
                "note": "weights saved by the method's official code",
                **weights_file_fields(checkpoint)}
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


def check_config(config: EvalConfig) -> None:
    """Every one-line refusal of a bad run, before anything is written: a refused run
    leaves no --out behind."""
    get_task(config.task)
    get_method(config.method)
    validate_splits(config.splits)
    get_preset(config.sim_preset)
    _check_method(config)
    _check_out(config)


def _check_out(config: EvalConfig) -> None:
    """A summary.json without our run.json is another tool's, or one copied alone: it
    would be overwritten. (Records without run.json get their own refusal, in
    `_ensure_run_config`: their parameters cannot be proven.)"""
    if ((config.out / SUMMARY).exists() and not (config.out / RUN_CONFIG).exists()
            and not (config.out / RECORDS).exists()):
        raise ValueError(f"{config.out / SUMMARY} has no {RUN_CONFIG} beside it, so it is not "
                         "a run of this harness and would be overwritten; choose another "
                         "--out or delete it")


def evaluate(config: EvalConfig, checked: bool = False) -> dict:
    """Run (or resume) the evaluation and write `summary.json`; returns the summary.

    `checked`: `check_config` already passed for a config that differs only in its task
    and --out (`--task all`), so the checkpoint is not loaded again to check it."""
    if checked:
        _check_out(config)
    else:
        check_config(config)
    writable_directory(config.out, "--out")
    writable_directory(config.cache_dir, "the cache")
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
    """Run `todo`, appending each episode's record (and its seconds, harness/protocol/timings.py);
    `invocation` receives this call's wall seconds for references and for episodes.

    Episodes go in chunks of EPISODE_CHUNK, each chunk's references first: only one
    chunk's references (subgoal frames, masks) are held at a time."""
    invocation["references_seconds"] = invocation["episodes_seconds"] = 0.0
    bar = tqdm(total=len(plans), initial=len(plans) - len(todo), unit="ep",
               desc=f"{config.method} on {config.task}", disable=not config.progress)
    for start in range(0, len(todo), EPISODE_CHUNK):
        _run_chunk(config, todo[start:start + EPISODE_CHUNK], records_path, invocation,
                   executor, bar)
    bar.close()


def _run_chunk(config: EvalConfig, todo: list[EpisodePlan], records_path: Path,
               invocation: dict[str, float], executor: Executor, bar: tqdm) -> None:
    """The references of `todo`, then its episodes, each recorded as it finishes."""
    t0 = time.monotonic()
    references = dict(_references(config, todo, executor))
    references_seconds = time.monotonic() - t0
    invocation["references_seconds"] += references_seconds
    specs = [_spec(config, p, references[k].depth_after) for k, p in enumerate(todo)]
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
    invocation["episodes_seconds"] += time.monotonic() - t0 - references_seconds
