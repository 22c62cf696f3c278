"""Summaries (and their records) read into the measured cells of a results table.

One cell is one (method, task, split, demonstrations) of one run's summary.json. The
number of demonstrations comes from `summary["training"]["demos_per_task"]`
(harness.evaluation records it from the checkpoint's training.json). Scripted methods
(oracle, noop, random, ...) have `training` None: they learn nothing, so their cell has
`demos` None and a layout shows it under every demonstration count (harness.report.tables).

A cell keeps where it came from (the run directory, its episode seeds, episode count and
simulator preset), so a table can say which runs every number rests on, and optionally
the per-episode outcomes of records.jsonl, which the bootstrap and the paired comparison
resample (harness.report.intervals). It also keeps what makes its number no model's measure: the
split's method-error and diverged episode counts, and whether the run was untrained (a
learned method evaluated without a checkpoint); harness.report.tables marks those cells and
ranks none of them. An untrained run is a learned run on 0 demonstrations, so it gets a
column of its own and never stands in for a scripted method or a trained run.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from harness.protocol.records import read_records
from harness.report.intervals import Outcome
from harness.util.jsonvalues import parameters_digest

SUMMARY = "summary.json"  # harness.evaluation.SUMMARY, without importing the simulator
RECORDS = "records.jsonl"  # harness.evaluation.RECORDS
# what each rate counts as a trial (harness.protocol.metrics.summarise_split)
RATE_TRIALS = {"success_rate": "steps", "method_step_success_rate": "method_steps",
               "episode_success_rate": "scored_episodes"}
EpisodeKey = tuple[str, int]  # (split, episode seed): the same seed is the same episode


@dataclass(frozen=True)
class MeasuredCell:
    method: str
    task: str
    split: str
    demos: int | None  # demonstrations per task; None: scripted, or unknown (see learned)
    learned: bool  # the run evaluated a checkpoint
    rate: str
    value: float | None  # the summary's rate (None: nothing to average)
    successes: int
    trials: int
    episodes: int
    scored_episodes: int
    seeds: tuple[int, ...]
    preset: str
    source: Path  # the run directory
    # the first 8 hex digits of the digest of the preset's SimConfig.key() (the digests
    # tests/sim/test_config.py pins): the same preset name has had two physics
    # (docs/simulator.md, "Cache keys of later fields"); None for a summary without it
    physics: str | None = None
    outcomes: dict[EpisodeKey, Outcome] | None = None  # None: records not read or unusable
    outcomes_note: str | None = None  # why outcomes is None, when records were asked for
    # the split's counts (harness.evaluation `_split_summary`, harness.protocol.metrics); 0 for a
    # summary written before they were counted
    method_error_episodes: int = 0
    diverged_episodes: int = 0
    reference_diverged_episodes: int = 0
    untrained: bool = False  # a learned method without a checkpoint (see `is_untrained`)
    # the method preset the checkpoint was trained with (its training.json); None for a
    # scripted method or a checkpoint that does not say
    method_preset: str | None = None


def find_summaries(paths: Sequence[Path]) -> list[Path]:
    """The summary.json files of `paths`: files as given, directories searched below."""
    found: list[Path] = []
    for path in paths:
        if path.is_dir():
            found.extend(sorted(path.rglob(SUMMARY)))
        elif path.is_file():
            found.append(path)
        else:
            raise ValueError(f"{path}: no such file or directory (give summary.json files "
                             "or directories that hold them)")
    return list(dict.fromkeys(p.resolve() for p in found))


def load_summary(path: Path) -> dict:
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path} is not readable JSON ({err})") from err
    if not isinstance(summary, dict) or not {"method", "task", "splits"} <= set(summary):
        raise ValueError(f"{path} is not a summary of `harness eval` (no method, task, splits)")
    return summary


def episode_outcomes(records: Iterable[dict], split: str, rate: str) -> dict[EpisodeKey, Outcome]:
    """Per scored episode of `split`, its successes and trials under `rate`.

    The first record of an episode wins and episodes whose oracle reference diverged are
    not scored, exactly as harness.evaluation.summarise and harness.protocol.metrics do."""
    first: dict[tuple[str, int], dict] = {}
    for record in records:
        first.setdefault((record["split"], record["episode"]), record)
    outcomes = {}
    for (record_split, episode), record in sorted(first.items()):
        if record_split != split or record["status"] == "reference_diverged":
            continue
        steps = record["steps"]
        method = [s for s in steps if s["method_acts"]]
        if rate == "success_rate":
            outcome = Outcome(sum(bool(s["success"]) for s in steps), len(steps))
        elif rate == "method_step_success_rate":
            outcome = Outcome(sum(bool(s["success"]) for s in method), len(method))
        else:
            outcome = Outcome(int(all(s["success"] for s in method)), 1)
        outcomes[(split, int(record.get("seed", episode)))] = outcome
    return outcomes


@cache
def _needs_training(method: str) -> bool:
    """The method's `needs_training`; False for a method that does not load here (a plugin
    not installed, or broken): a table reads stored results and must not fail on them, so
    such a summary is taken at its word (no checkpoint, no training: scripted)."""
    from harness.methods.registry import get_method

    try:
        return bool(type(get_method(method)).needs_training)
    except Exception:  # whatever a plugin raises on import
        return False


def is_untrained(summary: dict) -> bool:
    """Whether the run evaluated a learned method without a checkpoint (a randomly
    initialised model): harness.evaluation writes `untrained` for it. A summary written
    before that key is trained when it names a checkpoint or its method learns nothing."""
    flag = summary.get("untrained")
    if flag is not None:
        return bool(flag)
    return summary.get("checkpoint") is None and _needs_training(str(summary["method"]))


def _demos(summary: dict) -> tuple[int | None, bool]:
    """(demonstrations per task, learned); an untrained run learned from 0."""
    if is_untrained(summary):
        return 0, True
    training = summary.get("training")
    if training is None:
        return None, False
    demos = training.get("demos_per_task")
    return (demos if isinstance(demos, int) else None), True


def summary_cells(summary: dict, source: Path, rate: str,
                  records: list[dict] | None = None) -> list[MeasuredCell]:
    """One cell per split of a summary; with `records`, each cell carries its episodes'
    outcomes when they add up to the summary's counts (otherwise a note says why not)."""
    demos, learned = _demos(summary)
    untrained = is_untrained(summary)
    cells = []
    for split, stats in summary["splits"].items():
        trials = int(stats[RATE_TRIALS[rate]])
        value = stats[rate]
        successes = 0 if value is None else round(value * trials)
        outcomes, note = None, None
        if records is not None:
            outcomes = episode_outcomes(records, split, rate)
            counted = (sum(o.successes for o in outcomes.values()),
                       sum(o.trials for o in outcomes.values()))
            if not records:
                outcomes, note = None, f"no {RECORDS} in {source}"
            elif counted != (successes, trials):
                outcomes, note = None, (f"{source / RECORDS} does not add up to its "
                                        f"{SUMMARY} (rerun `harness eval` to resummarise)")
        cells.append(MeasuredCell(
            method=summary["method"], task=summary["task"], split=split, demos=demos,
            learned=learned, rate=rate, value=value, successes=successes, trials=trials,
            episodes=int(stats["episodes"]), scored_episodes=int(stats["scored_episodes"]),
            seeds=tuple(summary.get("episode_seeds", ())),
            preset=str(summary.get("sim_preset", "?")), source=source,
            physics=physics_of(summary), outcomes=outcomes, outcomes_note=note,
            method_error_episodes=int(stats.get("method_error_episodes", 0)),
            diverged_episodes=int(stats.get("diverged_episodes", 0)),
            reference_diverged_episodes=int(stats.get("reference_diverged_episodes", 0)),
            untrained=untrained, method_preset=_method_preset(summary)))
    return cells


def _method_preset(summary: dict) -> str | None:
    preset = (summary.get("training") or {}).get("method_preset")
    return preset if isinstance(preset, str) else None


def physics_of(summary: dict) -> str | None:
    """The short physics digest of a summary's `sim_config` (None when it has none)."""
    key = summary.get("sim_config")
    return parameters_digest(key)[:8] if isinstance(key, dict) else None


# how `harness table` chooses between two runs of one cell (--pick)
PICKS = ("newest", "error")


@dataclass(frozen=True)
class DroppedRun:
    """A run whose cell another run also covers: `shown` is the newer one, which the table
    shows, so a footnote can say which number was left out and where it is."""

    method: str
    task: str
    split: str
    shown: Path
    dropped: Path


def validate_pick(pick: str) -> str:
    if pick not in PICKS:
        raise ValueError(f"unknown --pick {pick!r}; valid choices: {', '.join(PICKS)}")
    return pick


def _written_ns(source: Path) -> tuple[int, str]:
    """When a run's summary was last written (each resumed `harness eval` rewrites it), and
    its path to break a tie the same way on every machine."""
    return (source / SUMMARY).stat().st_mtime_ns, str(source)


def keep_newest(kept: dict, dropped: list, key: tuple, item, written, pick: str,
                twice) -> None:
    """Put `item` under `key` in `kept`, or, when `key` already holds one, keep the later
    written (`written(item)`: a sortable when) and append (key, the other) to `dropped`;
    with `pick` "error" a second item is a ValueError of `twice(the one already kept)`."""
    other = kept.get(key)
    if other is None:
        kept[key] = item
        return
    if pick == "error":
        raise ValueError(twice(other))
    old, new = sorted((other, item), key=written)
    kept[key] = new
    dropped.append((key, old))


def load_cells_and_dropped(paths: Sequence[Path], rate: str, with_outcomes: bool = False,
                           pick: str = "newest"
                           ) -> tuple[list[MeasuredCell], list[DroppedRun]]:
    """The cells of every summary under `paths`, one run per cell, and the runs left out.

    Two runs for one cell (the quickstart's one-task run and a later `--task all` into
    another directory, say) are an ordinary result of following the README, so by default
    the newest summary wins and the caller footnotes the other; `pick="error"` refuses
    them instead, for a table that must rest on exactly the runs given."""
    validate_pick(pick)
    cells: dict[tuple, MeasuredCell] = {}
    dropped: list[tuple[tuple, MeasuredCell]] = []  # (cell key, the run left out)
    for path in find_summaries(paths):
        summary = load_summary(path)
        # read even when no interval needs them: reading checks their digest chain
        # (harness/protocol/records.py), so a run whose records were edited is refused, not shown
        records = read_records(path.parent / RECORDS)
        for cell in summary_cells(summary, path.parent, rate,
                                  records if with_outcomes else None):
            key = (cell.method, cell.task, cell.split, cell.demos, cell.learned)
            keep_newest(cells, dropped, key, cell, lambda c: _written_ns(c.source), pick,
                        lambda other, c=cell: f"two runs for {c.method} on {c.task} "
                        f"{c.split}: {other.source} and {c.source}; give the paths of one, "
                        "or --pick newest")
    # named against the run finally shown, which is the newest of three or more too
    return list(cells.values()), [DroppedRun(key[0], key[1], key[2], cells[key].source,
                                             old.source) for key, old in dropped]


def load_cells(paths: Sequence[Path], rate: str, with_outcomes: bool = False,
               pick: str = "newest") -> list[MeasuredCell]:
    """The cells of every summary under `paths`, the newest run of each cell
    (`load_cells_and_dropped` says which runs were left out)."""
    return load_cells_and_dropped(paths, rate, with_outcomes, pick)[0]


def dropped_notes(dropped: Sequence[DroppedRun]) -> tuple[str, ...]:
    """One footnote per run left out: its cells and the newer run shown instead."""
    by_pair: dict[tuple[Path, Path], dict[tuple[str, str], list[str]]] = {}
    for run in dropped:
        cells = by_pair.setdefault((run.dropped, run.shown), {})
        cells.setdefault((run.method, run.task), []).append(run.split)
    notes = []
    for (old, new), cells in by_pair.items():
        what = "; ".join(f"{method} on {task} {', '.join(splits)}"
                         for (method, task), splits in cells.items())
        notes.append(f"Not shown: {old} ({what}), an older run of cells that the newer "
                     f"{new} also covers (--pick error refuses two runs for one cell)")
    return tuple(notes)


def load_not_applicable(paths: Sequence[Path]) -> frozenset[tuple[str, str, str]]:
    """(method, task, split) of every split a summary under `paths` marks not applicable
    (harness.evaluation: a method's `not_applicable_splits`); a table shows them as such."""
    return frozenset((summary["method"], summary["task"], split)
                     for path in find_summaries(paths)
                     for summary in [load_summary(path)]
                     for split in summary.get("not_applicable_splits") or {})


def seeds_text(seeds: Sequence[int]) -> str:
    """`0-9` for a contiguous range, else the seeds listed."""
    if not seeds:
        return "?"
    ordered = sorted(seeds)
    if ordered == list(range(ordered[0], ordered[-1] + 1)) and len(ordered) > 2:
        return f"{ordered[0]}-{ordered[-1]}"
    return ", ".join(str(s) for s in ordered)
