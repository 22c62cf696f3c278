"""The BiFold paper's bimanual tables in its layout, as generic Tables (table_render.py).

* Table III (`--layout table3`): rows are methods, columns the garments of the bimanual
  tasks (docs/bimanual.md; the paper's skirt, top, trousers and T-shirt, then our towel),
  each with the error (mm), the mIoU (%) and the success (IoU >= 80, %) of docs/protocol.md,
  "Success on the bimanual tasks". Read from the runs' summary.json (the success rate, as
  Table I) and records.jsonl (the error and the IoU, over the steps the rate counts), one
  row group per split.
* Table II (`--layout table2`): rows are methods, columns the paper's six image metrics
  (docs/protocol.md, "Image metrics (Table II)"), read from the `image_metrics.json` that
  benchmarks/image_metrics.py writes into a checkpoint.

With --published, the paper's numbers (results/published-results.json) follow as a row
group of their own: they were measured in SoftGym on the paper's test partition, which
has no splits, so they sit beside the measured rows rather than in their columns.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from harness.protocol.records import read_records
from harness.report.intervals import CAPTIONS, Outcome, bootstrap_interval, validate_interval
from harness.report.table_data import RECORDS, MeasuredCell, keep_newest
from harness.report.table_render import (
    BLANK,
    MISSING,
    MISSING_TEXT,
    NOT_APPLICABLE,
    NOT_APPLICABLE_TEXT,
    Cell,
    Column,
    Flag,
    Row,
    RowGroup,
    Table,
    emphasise,
)
from harness.report.tables import (
    FLOORS,
    METHOD_TITLES,
    NOT_APPLICABLE_SPLITS,
    RATE_CAPTIONS,
    REFERENCES,
    SPLIT_GROUP_TITLES,
    SPLIT_ORDER,
    TableOptions,
    _Context,
    _flag_keys,
    _interval,
    _letter,
    _provenance,
    _without_markers,
    cell_warnings,
    preset_note,
    row_title,
    validate_rate,
)

BIMANUAL_LAYOUTS = ("table2", "table3")
TASK_PREFIX = "bimanual_"  # tasks/bimanual/suite.py names every bimanual task so
# the paper's Table III columns, then ours (the paper has no towel)
GARMENTS = ("skirt", "top", "trousers", "tshirt", "towel")
GARMENT_TITLES = {"skirt": "Skirt", "top": "Top", "trousers": "Trousers",
                  "tshirt": "T-shirt", "towel": "Towel"}
PAPER_METHODS = ("deng", "bifold_no_context", "bifold")  # the paper's row order
# (key, title, higher is better)
TABLE3_METRICS = (("error_mm", "Error (mm)", False), ("miou", "mIoU (%)", True),
                  ("success", "Success IoU>=80 (%)", True))
TABLE2_METRICS = (("ap_5", "AP5", True), ("ap_10", "AP10", True), ("ap_20", "AP20", True),
                  ("ap_50", "AP50", True), ("kp_mse_px", "KP-MSE (px)", False),
                  ("quantile", "Quantile (%)", True))
PUBLISHED_KEYS = {"table2": "table2_bimanual_image_metrics",
                  "table3": "table3_bimanual_softgym"}
PUBLISHED_TABLE3 = {"error_mm": "error_mm", "miou": "miou", "success": "success_iou80"}
PUBLISHED_TABLE2 = {"ap_5": "AP5", "ap_10": "AP10", "ap_20": "AP20", "ap_50": "AP50",
                    "kp_mse_px": "KP-MSE", "quantile": "Quantile"}
PUBLISHED_GROUP = "published (BiFold paper, SoftGym)"
MEASURED_GROUP = "measured here (PyBullet)"
IMAGE_METRICS = "image_metrics.json"  # benchmarks/image_metrics.py OUTPUT
IMAGE_METRICS_GLOB = "image_metrics*.json"  # and image_metrics-random.json, its floor
PUBLISHED_NOTE = "published-results.json (SoftGym)"


def is_bimanual_layout(layout: str) -> bool:
    return layout in BIMANUAL_LAYOUTS


def _garment(task: str) -> str:
    return task.removeprefix(TASK_PREFIX)


def _garments(tasks: Sequence[str]) -> list[str]:
    found = {_garment(t) for t in tasks}
    return list(GARMENTS) + sorted(found - set(GARMENTS))


# ---- rows -----------------------------------------------------------------------------------

RowKey = tuple[str, int | None, bool]  # (method, demonstrations per task, learned)


def _row_keys(found: Sequence[RowKey], published: Sequence[str], floors: bool
              ) -> list[RowKey]:
    """The paper's methods first (its order), then other methods, then the oracle and the
    floors (with --floors, the floors' rows even where they have no result); a learned
    method gets a row per number of demonstrations it was trained on."""
    keys = sorted(set(found), key=lambda k: (k[1] is None, k[1] or 0, k[2]))
    by_method: dict[str, list[RowKey]] = {}
    for key in keys:
        by_method.setdefault(key[0], []).append(key)
    for method in published:  # a published method with no measured row still gets one
        by_method.setdefault(method, [(method, None, True)])
    special = set(REFERENCES) | set(FLOORS)
    order = [m for m in PAPER_METHODS if m in by_method]
    order += sorted(set(by_method) - set(PAPER_METHODS) - special)
    order += [m for m in REFERENCES if m in by_method]
    order += [m for m in FLOORS if m in by_method or floors]
    return [key for method in order for key in by_method.get(method, [(method, None, False)])]


def _row_label(key: RowKey, keys: Sequence[RowKey], cells: list[MeasuredCell],
               presets: dict[str, set] | None = None) -> str:
    """The method's title with its preset (as Table I's rows), and the number of
    demonstrations where a method has rows for several."""
    method, demos, learned = key
    title = row_title(method, cells) if cells else METHOD_TITLES.get(method, method)
    preset = (presets or {}).get(method, set())
    if len(preset) == 1 and None not in preset:
        (name,) = preset
        note = preset_note(method, name)
        title = f"{title} ({name}: {note})" if note else f"{title} ({name})"
    if learned and demos == 0:
        return f"{title}, untrained"
    if learned and sum(k[0] == method for k in keys) > 1:
        return f"{title}, {'?' if demos is None else demos} demos"
    return title


def _rows(groups_rows: list[tuple[RowKey, tuple[Cell, ...]]], keys: Sequence[RowKey],
          cells: list[MeasuredCell], presets: dict[str, set] | None = None
          ) -> tuple[Row, ...]:
    rows: list[Row] = []
    for key, row_cells in groups_rows:
        reference = key[0] in REFERENCES or key[0] in FLOORS
        first_reference = reference and bool(rows) and all(r.ranked for r in rows)
        rows.append(Row(_row_label(key, keys, cells, presets), row_cells,
                        ranked=not reference, rule_above=first_reference))
    return tuple(rows)


# ---- Table III --------------------------------------------------------------------------------

@dataclass(frozen=True)
class StepMeans:
    """Per scored episode, the sum and count of its error (m) and of its IoU over the steps
    a rate counts: a pooled mean, resampled by episode as the rates are."""

    error: dict[tuple[str, int], Outcome]
    iou: dict[tuple[str, int], Outcome]


def step_means(records: list[dict], split: str, rate: str) -> StepMeans:
    """The error and IoU of `split` over the steps `rate` counts: every scored step for
    success_rate (oracle steps included, as the rate), the method's steps otherwise. The
    first record of an episode wins and an episode whose oracle reference diverged is not
    scored, as in harness.report.table_data.episode_outcomes; a step lost to a diverged
    simulation has no error or IoU and is left out, as harness.protocol.metrics does."""
    first: dict[tuple[str, int], dict] = {}
    for record in records:
        first.setdefault((record["split"], record["episode"]), record)
    error, iou = {}, {}
    for (record_split, episode), record in sorted(first.items()):
        if record_split != split or record["status"] == "reference_diverged":
            continue
        steps = [s for s in record["steps"] if rate == "success_rate" or s["method_acts"]]
        key = (split, int(record.get("seed", episode)))
        errors = [s["error_m"] for s in steps if s.get("error_m") is not None]
        ious = [s["mask_iou"] for s in steps if s.get("mask_iou") is not None]
        error[key] = Outcome(sum(errors), len(errors))  # type: ignore[arg-type]
        iou[key] = Outcome(sum(ious), len(ious))  # type: ignore[arg-type]
    return StepMeans(error, iou)


def _pooled(outcomes: dict) -> float | None:
    trials = sum(o.trials for o in outcomes.values())
    return None if trials == 0 else sum(o.successes for o in outcomes.values()) / trials


def _mean_cell(outcomes: dict, scale: float, options: TableOptions, note: str,
               marker: str, flags: tuple[Flag, ...], context: _Context) -> Cell:
    value = _pooled(outcomes)
    if value is None:
        return Cell(state=MISSING, note=f"no step with a value in {note}")
    interval = None
    if options.interval == "bootstrap":
        bounds = bootstrap_interval(list(outcomes.values()))
        interval = None if bounds is None else (scale * bounds[0], scale * bounds[1])
    elif options.interval == "wilson":
        context.interval_notes.add("a Wilson interval is for a proportion, so the error and "
                                   "mIoU columns have none (use --ci bootstrap)")
    return Cell(value=scale * value, interval=interval, marker=marker, note=note,
                flags=flags, ranked=not flags)


def _table3_cells(cell: MeasuredCell, options: TableOptions, context: _Context
                  ) -> tuple[Cell, Cell, Cell]:
    provenance = _provenance(cell)
    marker = context.provenances.setdefault(provenance, _letter(len(context.provenances)))
    flags = tuple(Flag("", text) for text in cell_warnings(cell))
    means = step_means(read_records(cell.source / RECORDS), cell.split, cell.rate)
    note = f"{cell.source}; {provenance}"
    success = Cell(value=None if cell.value is None else 100 * cell.value,
                   interval=_interval(cell, options.interval, context), marker=marker,
                   note=f"{note}; {cell.successes} of {cell.trials}", flags=flags,
                   ranked=not flags)
    return (_mean_cell(means.error, 1000.0, options, note, marker, flags, context),
            _mean_cell(means.iou, 100.0, options, note, marker, flags, context), success)


def _published_table3(options: TableOptions, method: str, garment: str) -> list[Cell]:
    table = (options.published or {}).get(PUBLISHED_KEYS["table3"], {})
    out = []
    for key, _, _ in TABLE3_METRICS:
        value = (table.get(PUBLISHED_TABLE3[key]) or {}).get(method, {}).get(garment)
        out.append(Cell(state=BLANK) if value is None
                   else Cell(value=float(value), note=PUBLISHED_NOTE))
    return out


def _published_methods(options: TableOptions, layout: str) -> list[str]:
    if options.published is None:
        return []
    table = options.published.get(PUBLISHED_KEYS[layout], {})
    if layout == "table2":
        return [m for m in table if m != "metrics"]
    return sorted({m for by_method in table.values() for m in by_method})


def table3(cells: list[MeasuredCell], options: TableOptions) -> Table:
    """Table III of the bimanual tasks' measured cells (and the published rows)."""
    validate_rate(options.rate)
    if options.interval is not None:
        validate_interval(options.interval)
    cells = [c for c in cells if c.task.startswith(TASK_PREFIX)]
    index = {(c.method, c.task, c.split, c.demos, c.learned): c for c in cells}
    garments = _garments([c.task for c in cells])
    published = _published_methods(options, "table3")
    measured_keys = _row_keys([(c.method, c.demos, c.learned) for c in cells]
                              + [(m, None, False) for m, _, _ in options.not_applicable
                                 if not any(c.method == m for c in cells)],
                              published, options.floors)
    context = _Context()
    groups = []
    for split in SPLIT_ORDER:
        row_cells = []
        for key in measured_keys:
            method, demos, learned = key
            out: list[Cell] = []
            for garment in garments:
                task = TASK_PREFIX + garment
                if (split in NOT_APPLICABLE_SPLITS.get(method, ())
                        or (method, task, split) in options.not_applicable):
                    out += [Cell(state=NOT_APPLICABLE)] * 3
                elif (found := index.get((method, task, split, demos, learned))) is None:
                    out += [Cell(state=MISSING)] * 3
                else:
                    out += _table3_cells(found, options, context)
            row_cells.append((key, tuple(out)))
        groups.append(RowGroup(SPLIT_GROUP_TITLES[split], _rows(row_cells, measured_keys,
                                                                cells)))
    if published:
        rows = [((m, None, True), tuple(c for g in garments
                                        for c in _published_table3(options, m, g)))
                for m in PAPER_METHODS if m in published]
        groups.append(RowGroup(PUBLISHED_GROUP, _rows(rows, [], [])))
    columns = tuple(Column((GARMENT_TITLES.get(g, g), title), higher_is_better=higher)
                    for g in garments for _, title, higher in TABLE3_METRICS)
    return _finish(Table(caption=_caption3(options), stub="Method / Garment",
                         columns=columns, groups=tuple(groups), label="tab:table3"),
                   context, options)


def _caption3(options: TableOptions) -> str:
    basis = ("every scored step, the oracle's steps included" if options.rate == "success_rate"
             else "the steps the method performs")
    parts = ["Bimanual tasks, the BiFold paper's Table III layout: per garment, the error "
             "(mm, mean vertex distance to the oracle's cloth after the same step), the mIoU "
             "(%) of the cloth mask with the oracle's, and the success (%, mask IoU >= 0.8; "
             f"rate: {RATE_CAPTIONS[options.rate]}); error and mIoU over {basis}.",
             "Best per column and split in bold (lowest error); the oracle and the floors "
             "are not ranked."]
    if options.interval is not None:
        parts.append(f"Brackets: {CAPTIONS[options.interval]}.")
    parts.append("Towel is our rectangle; the paper has no towel column.")
    if options.published is not None:
        parts.append("Published rows are the BiFold paper's numbers, measured in SoftGym "
                     "(NVIDIA FleX) on its test partition of human VR demonstrations, which "
                     "has no splits: not targets for PyBullet.")
    return " ".join(parts)


# ---- Table II ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class ImageMetrics:
    """One image_metrics.json (benchmarks/image_metrics.py)."""

    method: str
    demos: int | None
    learned: bool
    method_preset: str | None
    metrics: dict
    source: Path
    provenance: str


def find_image_metrics(paths: Sequence[Path]) -> list[Path]:
    """The image_metrics.json files of `paths`: files as given, directories searched."""
    found: list[Path] = []
    for path in paths:
        if path.is_dir():
            found.extend(sorted(path.rglob(IMAGE_METRICS_GLOB)))
        elif path.is_file() and path.name.endswith(".json"):
            found.append(path)
        elif not path.exists():
            raise ValueError(f"{path}: no such file or directory (give {IMAGE_METRICS} "
                             "files or directories that hold them)")
    return list(dict.fromkeys(p.resolve() for p in found))


def load_image_metrics(path: Path) -> ImageMetrics | None:
    """One file's row; None for a JSON that is not an image_metrics.json (a summary.json
    given on the command line, say); ValueError (one line) for a broken one."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path} is not readable JSON ({err})") from err
    if not isinstance(data, dict) or data.get("kind") != "image_metrics":
        if Path(path.name).match(IMAGE_METRICS_GLOB):
            raise ValueError(f"{path} is not written by benchmarks/image_metrics.py "
                             "(no \"kind\": \"image_metrics\")")
        return None
    missing = [k for k, _, _ in TABLE2_METRICS if k not in (data.get("metrics") or {})]
    if "method" not in data or missing:
        raise ValueError(f"{path} lacks {', '.join(missing) or 'method'}; rerun "
                         "benchmarks/image_metrics.py")
    floor = bool(data.get("floor"))
    size = "x".join(str(n) for n in data.get("image_size") or ()) or "?"
    provenance = (f"{data.get('split', '?')} split of {data.get('dataset', '?')}, "
                  f"{data.get('steps', '?')} steps ({data['metrics'].get('keypoints', '?')} "
                  f"keypoints), {size} px images")
    demos = data.get("demos_per_task")
    return ImageMetrics(method=str(data["method"]),
                        demos=demos if isinstance(demos, int) else None,
                        learned=not floor, method_preset=data.get("method_preset"),
                        metrics=data["metrics"], source=path, provenance=provenance)


def load_table2_rows(paths: Sequence[Path], pick: str = "newest"
                     ) -> tuple[list[ImageMetrics], tuple[str, ...]]:
    """One result per (method, demonstrations), the newest by default (`--pick error`
    refuses two), and a footnote per file left out."""
    rows: dict[RowKey, ImageMetrics] = {}
    dropped: list[tuple[RowKey, ImageMetrics]] = []
    for path in find_image_metrics(paths):
        result = load_image_metrics(path)
        if result is None:
            continue
        key = (result.method, result.demos, result.learned)
        keep_newest(rows, dropped, key, result,
                    lambda r: (r.source.stat().st_mtime_ns, str(r.source)), pick,
                    lambda other, r=result: f"two image metrics for {r.method}: "
                    f"{other.source} and {r.source}; give the paths of one, or --pick newest")
    # named against the file finally shown, the newest of three or more too
    return list(rows.values()), tuple(
        f"Not shown: {old.source}, older image metrics of {key[0]} than {rows[key].source}"
        for key, old in dropped)


def table2(results: list[ImageMetrics], options: TableOptions) -> Table:
    """Table II of image_metrics.json results (and the published rows)."""
    published = _published_methods(options, "table2")
    index = {(r.method, r.demos, r.learned): r for r in results}
    keys = _row_keys(list(index), published, options.floors)
    context = _Context()
    measured = []
    for key in keys:
        result = index.get(key)
        if result is None:
            measured.append((key, tuple(Cell(state=MISSING) for _ in TABLE2_METRICS)))
            continue
        marker = context.provenances.setdefault(result.provenance,
                                                _letter(len(context.provenances)))
        measured.append((key, tuple(
            Cell(state=MISSING) if result.metrics.get(k) is None
            else Cell(value=float(result.metrics[k]), marker=marker,
                      note=f"{result.source}; {result.provenance}")
            for k, _, _ in TABLE2_METRICS)))
    if options.interval is not None:
        context.interval_notes.add(f"{IMAGE_METRICS} holds pooled metrics, so Table II has "
                                   "no intervals")
    presets: dict[str, set] = {}
    for result in results:
        if result.learned:
            presets.setdefault(result.method, set()).add(result.method_preset)
    groups = [RowGroup(MEASURED_GROUP, _rows(measured, keys, [], presets))]
    if published:
        table = options.published[PUBLISHED_KEYS["table2"]]  # type: ignore[index]
        names = table.get("metrics", [])
        rows = []
        for method in (m for m in PAPER_METHODS if m in published):
            values = dict(zip(names, table[method], strict=False))
            rows.append(((method, None, True), tuple(
                Cell(state=BLANK) if values.get(PUBLISHED_TABLE2[k]) is None
                else Cell(value=float(values[PUBLISHED_TABLE2[k]]), note=PUBLISHED_NOTE)
                for k, _, _ in TABLE2_METRICS)))
        groups.append(RowGroup(PUBLISHED_GROUP, _rows(rows, [], [])))
    columns = tuple(Column((title,), higher_is_better=higher)
                    for _, title, higher in TABLE2_METRICS)
    return _finish(Table(caption=_caption2(options), stub="Method", columns=columns,
                         groups=tuple(groups), label="tab:table2"), context, options)


def _caption2(options: TableOptions) -> str:
    parts = ["Bimanual image metrics, the BiFold paper's Table II layout: AP at 5, 10, 20 "
             "and 50 px (%, a keypoint within the distance, or an idle arm left idle), "
             "KP-MSE (px, the mean distance of an acting arm's pick and place to the "
             "demonstration's) and the quantile (%) of the demonstrated pixel in the "
             "predicted map, over held-out demonstration steps (docs/protocol.md, \"Image "
             "metrics (Table II)\").",
             "Best per column in bold (lowest KP-MSE); the floors are not ranked."]
    if options.published is not None:
        parts.append("Published rows are the BiFold paper's, on 384 x 384 images of its "
                     "own test partition: pixel thresholds are not the same distances on "
                     "our images.")
    return " ".join(parts)


def _finish(table: Table, context: _Context, options: TableOptions) -> Table:
    keyed, warned = _flag_keys(list(table.groups), first=0 if len(context.provenances) == 1
                               else len(context.provenances))
    notes = [f"{MISSING_TEXT}: no result found (missing, not zero); {NOT_APPLICABLE_TEXT}: "
             "the method does not apply."]
    if len(context.provenances) == 1:
        notes.append(f"All measured cells: {next(iter(context.provenances))}.")
    else:
        notes += [f"{marker}: {text}." for text, marker in context.provenances.items()]
    notes += [f"{key}: {text}; not ranked." for text, key in warned.items()]
    notes += [f"{note}." for note in options.dropped]
    notes += [f"No interval: {note}." for note in sorted(context.interval_notes)]
    table = replace(table, groups=keyed, footnotes=tuple(notes))
    if len(context.provenances) == 1:
        table = _without_markers(table)
    return emphasise(table, second=False)
