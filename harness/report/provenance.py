"""What each run of a results directory rests on, read from the files a run leaves.

`harness report` shows it beside the numbers, so that a reader can tell which physics,
which demonstrations, which code and which checkpoint made every cell. Nothing here is
recomputed; each field names the file it came from:

* summary.json (harness/evaluation.py `summarise`): method, task, splits, seeds, preset, the
  physics (`sim_config`, whose digest `harness table` prints), the checkpoint and what it
  was trained on (`training`), the versions;
* run.json: the run's identity (method config, the generator revision when past its first);
* timings.json (harness/protocol/timings.py): episode seconds and act() latency;
* training.json and training_timing.json of the training (`harness train` writes both into
  the checkpoint directory): the dataset, the method preset and the training seconds. A
  checkpoint that is not on this machine (the committed runs' are not: results/README.md)
  is matched with a training directory under the results directory that names the same
  method, dataset and method preset.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

from harness.methods.release import is_release
from harness.protocol.timings import TIMINGS, TRAINING_TIMING
from harness.report.table_data import SUMMARY, find_summaries, load_summary, physics_of

RUN_CONFIG = "run.json"  # harness.evaluation.RUN_CONFIG, without importing the simulator
TRAINING = "training.json"  # what `harness train` writes (harness/cli.py)


@dataclass(frozen=True)
class Training:
    """A training's own record (training.json, training_timing.json)."""

    path: Path  # the directory holding training.json
    method: str | None
    method_preset: str | None
    dataset: str | None  # the dataset directory as trained on (its name is its cache key)
    demos_per_task: int | None
    device: str | None
    train_seconds: float | None
    sittings: int


@dataclass(frozen=True)
class RunProvenance:
    source: Path  # the run directory
    method: str
    task: str
    splits: tuple[str, ...]
    seeds: tuple[int, ...]
    preset: str
    physics: str | None  # the first 8 hex digits of the physics digest
    sim_revision: int | None  # SimConfig.key()'s `sim_revision` (absent: the first)
    generator_revision: int | None  # run.json's (absent: the first)
    checkpoint: str | None
    checkpoint_found: bool
    checkpoint_sha256: str | None  # only for a weights file
    dataset: str | None
    training: Training | None
    versions: dict
    episode_seconds_total: float | None
    act_seconds_mean: float | None
    act_seconds_p95: float | None
    untrained: bool
    committed: str | None  # the git commit that last changed the run directory, if any


def _json(path: Path) -> dict | None:
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def read_training(directory: Path) -> Training | None:
    """The training recorded in `directory` (None: no readable training.json there)."""
    stored = _json(directory / TRAINING)
    if stored is None:
        return None
    timing = _json(directory / TRAINING_TIMING) or {}
    parameters = stored.get("dataset_parameters") or {}
    seconds = timing.get("train_seconds")
    return Training(path=directory, method=stored.get("method"),
                    method_preset=stored.get("method_preset"), dataset=stored.get("dataset"),
                    demos_per_task=parameters.get("episodes"), device=stored.get("device"),
                    train_seconds=float(seconds) if isinstance(seconds, int | float) else None,
                    sittings=len(timing.get("sittings") or []))


def find_trainings(root: Path) -> list[Training]:
    """Every training directory under `root` (training.json without a summary beside it).
    A release's training.json is a copy of its training directory's (harness/methods/
    release.py), not another training: it would make the match of a run ambiguous."""
    found = []
    for path in sorted(root.rglob(TRAINING)):
        if not (path.parent / SUMMARY).exists() and not is_release(path.parent):
            training = read_training(path.parent)
            if training is not None:
                found.append(training)
    return found


def _matching_training(summary: dict, trainings: list[Training]) -> Training | None:
    """The training of a summary's checkpoint: its own directory when it is here, else the
    one training under the results directory with the same method, dataset and preset."""
    checkpoint = summary.get("checkpoint")
    if checkpoint and Path(checkpoint).is_dir():
        own = read_training(Path(checkpoint))
        if own is not None:
            return own
    trained = summary.get("training") or {}
    matches = [t for t in trainings if t.method == summary["method"]
               and t.dataset == trained.get("dataset")
               and t.method_preset == trained.get("method_preset")]
    return matches[0] if len(matches) == 1 else None


def git_commit(path: Path) -> str | None:
    """`<short hash> <date>` of the last commit that changed `path` (None: not in git)."""
    try:
        done = subprocess.run(["git", "log", "-1", "--format=%h %cs", "--", path.name],
                              cwd=path.parent, capture_output=True, text=True, timeout=30,
                              check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() or None


def run_provenance(summary_path: Path, trainings: list[Training]) -> RunProvenance:
    summary = load_summary(summary_path)
    run = _json(summary_path.parent / RUN_CONFIG) or {}
    timings = _json(summary_path.parent / TIMINGS) or {}
    checkpoint = summary.get("checkpoint")
    trained = summary.get("training") or {}
    training = _matching_training(summary, trainings) if checkpoint else None
    sim_config = summary.get("sim_config") or {}
    return RunProvenance(
        source=summary_path.parent, method=summary["method"], task=summary["task"],
        splits=tuple(summary["splits"]), seeds=tuple(summary.get("episode_seeds", ())),
        preset=str(summary.get("sim_preset", "?")), physics=physics_of(summary),
        sim_revision=sim_config.get("sim_revision"),
        generator_revision=run.get("generator_revision"),
        checkpoint=checkpoint, checkpoint_found=bool(checkpoint) and Path(checkpoint).exists(),
        checkpoint_sha256=trained.get("checkpoint_sha256") or run.get("checkpoint_sha256"),
        dataset=trained.get("dataset") or (training.dataset if training else None),
        training=training, versions=dict(summary.get("versions") or {}),
        episode_seconds_total=timings.get("episode_seconds_total"),
        act_seconds_mean=timings.get("act_seconds_mean"),
        act_seconds_p95=timings.get("act_seconds_p95"),
        untrained=bool(summary.get("untrained")), committed=git_commit(summary_path.parent))


def results_provenance(root: Path) -> tuple[list[RunProvenance], list[Training]]:
    """Every run under `root` with its provenance, and every training found there."""
    trainings = find_trainings(root)
    runs = [run_provenance(path, trainings) for path in find_summaries([root])]
    return runs, trainings
