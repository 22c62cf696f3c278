"""Result rows and tables in the layout of the paper's Table I (success %, per split)."""

from __future__ import annotations

from dataclasses import dataclass, replace

from harness.protocol.metrics import DEFAULT_RATE, RATES
from harness.report.intervals import (
    CAPTIONS,
    bootstrap_interval,
    paired_difference,
    validate_interval,
    wilson_interval,
)
from harness.report.table_data import RATE_TRIALS, MeasuredCell, seeds_text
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

SPLIT_TITLES = {"si": "SI", "usi": "USI", "ut": "UT"}
# what each rate averages over, for the count shown beside it
_RATE_BASIS = {"success_rate": ("steps", "steps"),
               "method_step_success_rate": ("method_steps", "method steps"),
               "episode_success_rate": ("scored_episodes", "episodes")}


def validate_rate(rate: str) -> str:
    if rate not in RATES:
        raise ValueError(f"unknown rate {rate!r}; valid rates: {', '.join(RATES)}")
    return rate


def _percent(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f}%"


# what a printed row says beside a split's rate, so that no failed run reads as a number
_ROW_PROBLEMS = (("method_error_episodes", "episodes with method errors"),
                 ("diverged_episodes", "diverged episodes"))


def summary_row(summary: dict, rate: str = DEFAULT_RATE) -> str:
    """One Markdown row: method, task, then the chosen rate and mean error per split; an
    untrained run and a split with method errors or divergences say so in the row."""
    validate_rate(rate)
    method = summary["method"] + (" (untrained)" if summary.get("untrained") else "")
    cells = [method, summary["task"]]
    for split, stats in summary["splits"].items():
        error = stats["mean_error_m"]
        error_text = "n/a" if error is None else f"{1000 * error:.1f} mm"
        count, unit = _RATE_BASIS[rate]
        problems = [f"{stats[key]} {what}" for key, what in _ROW_PROBLEMS
                    if stats.get(key)]
        cells.append(f"{SPLIT_TITLES.get(split, split)} {_percent(stats[rate])} "
                     f"({stats[count]} {unit}, err {error_text}"
                     + "".join(f"; {p}" for p in problems) + ")")
    for split in summary.get("not_applicable_splits", {}):  # harness.evaluation
        cells.append(f"{SPLIT_TITLES.get(split, split)} not applicable")
    return "| " + " | ".join(cells) + " |"


# the unimanual tables (this module), then the bimanual ones (harness/report/table_bimanual.py)
UNIMANUAL_LAYOUTS = ("table1", "table4")
LAYOUTS = (*UNIMANUAL_LAYOUTS, "table2", "table3")
SPLIT_ORDER = ("si", "usi", "ut")
SPLIT_GROUP_TITLES = {"si": "Seen instructions", "usi": "Unseen instructions",
                      "ut": "Unseen tasks"}
PUBLISHED_SPLITS = {"si": "seen_instructions", "usi": "unseen_instructions",
                    "ut": "unseen_tasks"}
TASK_TITLES = {"corner": "Corner", "triangle": "Triangle", "half": "Half",
               "tshirt": "T-shirt", "trousers": "Trousers"}
METHOD_TITLES = {"foldsformer": "Foldsformer", "cliport": "CLIPort", "deng": "Deng et al.",
                 "bifold_no_context": "BiFold w/o context", "bifold": "BiFold",
                 "cross_attention": "Cross-attention", "text_unet": "Text-conditioned U-Net",
                 "t5_text_encoder": "T5 text encoder", "oracle": "oracle (reference)",
                 "noop": "noop (floor)", "random": "random (floor)"}
PAPER_ORDER = {"table1": ("foldsformer", "cliport", "deng", "bifold_no_context", "bifold"),
               "table4": ("bifold", "cross_attention", "text_unet", "t5_text_encoder")}
PUBLISHED_KEYS = {"table1": "table1_unimanual_success_percent",
                  "table4": "table4_ablations_1000_demos_success_percent"}
TABLE4_DEMOS = 1000  # the paper's Table IV: 1000 demonstrations per task
REFERENCES = ("oracle",)  # shown, never ranked: the oracle replays the reference
FLOORS = ("noop", "random")  # shown whenever their runs are there, never ranked
# methods that cannot be run on a split: Foldsformer is goal-image conditioned, it reads
# no instruction (the paper's Table I lists it only under seen instructions); shown so
# even with no run of it. A run's summary.json also says which splits did not apply
# (`Method.not_applicable_splits`; TableOptions.not_applicable holds what the summaries say)
NOT_APPLICABLE_SPLITS = {"foldsformer": ("usi", "ut")}
MEASURED_BAND = "measured here (PyBullet)"
PUBLISHED_BAND = "published (BiFold paper, SoftGym)"
RATE_CAPTIONS = {
    "success_rate": "success_rate, every scored step with the oracle's steps included "
                    "(the paper's definition)",
    "method_step_success_rate": "method_step_success_rate, only the steps the method "
                                "performs",
    "episode_success_rate": "episode_success_rate, episodes in which every method step "
                            "succeeds",
}


COMPARE_ALL = "all"


def compare_pairs(options: TableOptions, cells: list[MeasuredCell],
                  methods: list[str]) -> list[tuple[str, str]]:
    """The (A, B) pairs of `--compare`, `all` spelled out in row order; a method with no
    run is a one-line ValueError."""
    have = {c.method for c in cells}
    learned = [m for m in methods if any(c.learned for c in cells if c.method == m)]
    pairs: list[tuple[str, str]] = []
    for a, b in options.compare or ():
        for name in ((b,) if a == COMPARE_ALL else (a, b)):
            if name not in have:
                raise ValueError(f"--compare: no run of method {name!r}; methods with runs: "
                                 f"{', '.join(sorted(have)) or 'none'}")
        for first in ([m for m in learned if m != b] if a == COMPARE_ALL else [a]):
            if (first, b) not in pairs:
                pairs.append((first, b))
    return pairs


def validate_layout(layout: str) -> str:
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; valid layouts: {', '.join(LAYOUTS)}")
    return layout


@dataclass(frozen=True)
class TableOptions:
    layout: str = "table1"
    rate: str = DEFAULT_RATE
    interval: str | None = None  # harness.report.intervals.INTERVALS, or no intervals
    # the floors' rows show whenever their runs are there (a method's number means little
    # beside no floor, README "Floors"); True shows them even without runs, as `?` rows
    floors: bool = False
    # footnotes of runs left out for a newer run of the same cell (table_data.dropped_notes)
    dropped: tuple[str, ...] = ()
    published: dict | None = None  # the contents of published-results.json
    # (A, B) pairs, each a row of A - B per split; A = COMPARE_ALL: every learned method but B
    compare: tuple[tuple[str, str], ...] | None = None
    # (method, task, split) the summaries mark not applicable (table_data.load_not_applicable)
    not_applicable: frozenset[tuple[str, str, str]] = frozenset()


@dataclass(frozen=True)
class _Column:
    band: str  # "measured" or "published"
    task: str
    demos: int | None  # None: Table IV (one count), or the single "any" column


def _tasks(cells: list[MeasuredCell]) -> list[str]:
    from tasks import list_tasks

    known = list_tasks()
    return known + sorted({c.task for c in cells} - set(known))


def _measured_demos(cells: list[MeasuredCell], layout: str) -> list[int | None]:
    """Table I: one column per number of demonstrations a learned run was trained on;
    with no learned run, one column (`any`), since scripted methods learn from none."""
    if layout == "table4":
        return [None]
    counts = sorted({c.demos for c in cells if c.learned and c.demos is not None})
    if any(c.learned and c.demos is None for c in cells):
        counts.append(None)  # a checkpoint whose training.json is unreadable: "unknown"
    return counts or [None]


def _columns(cells: list[MeasuredCell], options: TableOptions) -> list[_Column]:
    tasks = _tasks(cells)
    columns = [_Column("measured", t, d) for t in tasks
               for d in _measured_demos(cells, options.layout)]
    if options.published is not None:
        demos: list[int | None] = [100, 1000] if options.layout == "table1" else [None]
        columns += [_Column("published", t, d) for t in tasks if t in TASK_TITLES
                    for d in demos]
    return columns


def _column_path(column: _Column, options: TableOptions, learned: bool) -> tuple[str, ...]:
    path: tuple[str, ...] = (TASK_TITLES.get(column.task, column.task),)
    if options.layout == "table1":
        label = "any" if column.band == "measured" and not learned else (
            "unknown" if column.demos is None else str(column.demos))
        path += (label,)
    if options.published is not None:
        path = (MEASURED_BAND if column.band == "measured" else PUBLISHED_BAND, *path)
    return path


def _methods(cells: list[MeasuredCell], options: TableOptions) -> list[str]:
    """Paper methods first (in the paper's order), then other methods, then the oracle and
    the floors (with --floors, the floors' rows even where they have no run)."""
    measured = {c.method for c in cells}
    paper = PAPER_ORDER[options.layout]
    published = set()
    if options.published is not None:
        table = options.published.get(PUBLISHED_KEYS[options.layout], {})
        published = {m for split in PUBLISHED_SPLITS.values()
                     for m in (table.get(split) or {})}
    shown = measured | published | {m for m, _, _ in options.not_applicable}
    others = sorted(shown - set(paper) - set(REFERENCES) - set(FLOORS))
    methods = [m for m in paper if m in shown] + others
    methods += [m for m in REFERENCES if m in shown]
    methods += [m for m in FLOORS if m in shown or options.floors]
    return methods


def _measured_cell(index: dict, method: str, split: str, column: _Column,
                   layout: str) -> MeasuredCell | None:
    scripted = index.get((method, column.task, split, None, False))
    if scripted is not None:
        return scripted
    demos = TABLE4_DEMOS if layout == "table4" else column.demos
    return index.get((method, column.task, split, demos, True))


#: The rate each published Table I row fits. The BiFold paper copied its baseline rows
#: (Deng et al., CLIPort, Foldsformer) from Deng et al., who may aggregate otherwise than
#: BiFold's evaluator: their Half ut 0.0 and Deng's Corner ut 36 lie below our every-step
#: noop floor (33.3 and 60), which only a rate over the method's own steps allows. That is
#: our inference, not the papers' statement (README.md, "Results: Table I").
PUBLISHED_RATE_FITS = {"deng": "method_step_success_rate",
                       "cliport": "method_step_success_rate",
                       "foldsformer": "method_step_success_rate"}
OTHER_RATE_FLAG = ("published row that fits {fit} better than this table's rate (our "
                   "inference: it lies below the every-step noop floor somewhere)")


def _published_cell(options: TableOptions, method: str, split: str, column: _Column) -> Cell:
    table = (options.published or {}).get(PUBLISHED_KEYS[options.layout], {})
    if not any(method in (table.get(s) or {}) for s in PUBLISHED_SPLITS.values()):
        return Cell(state=BLANK)
    by_task = (table.get(PUBLISHED_SPLITS[split]) or {}).get(method)
    if by_task is None:
        return Cell(state=NOT_APPLICABLE)
    value = by_task.get(column.task)
    if isinstance(value, dict):
        value = value.get(str(column.demos))
    if value is None:
        return Cell(state=MISSING)
    fit = PUBLISHED_RATE_FITS.get(method, DEFAULT_RATE)
    if options.layout == "table1" and options.rate != fit:
        return Cell(value=float(value), note="published-results.json (SoftGym)",
                    flags=(Flag("", OTHER_RATE_FLAG.format(fit=fit)),), ranked=False)
    return Cell(value=float(value), note="published-results.json (SoftGym)")


def _provenance(cell: MeasuredCell) -> str:
    # a diverged oracle reference leaves its episode unscored for every method run on the
    # same preset and seeds alike, so it is said here and the cell is still ranked
    scored = ("" if cell.scored_episodes == cell.episodes
              else f" ({cell.scored_episodes} scored: the oracle reference of "
                   f"{cell.episodes - cell.scored_episodes} diverged)")
    physics = "" if cell.physics is None else f" (physics {cell.physics})"
    return (f"cloth preset {cell.preset}{physics}, episode seeds {seeds_text(cell.seeds)}, "
            f"{cell.episodes} episodes per split{scored}")


UNTRAINED_NOTE = ("untrained: a learned method evaluated without a checkpoint (a smoke "
                  "test of a randomly initialised model)")


def cell_warnings(cell: MeasuredCell) -> tuple[str, ...]:
    """What makes a cell's number no trained model's measure, one footnote text each.

    Method errors and divergences are scored as failed steps, so such a number looks like a
    rate but partly counts crashes; a refused step (an action the protocol rejected) is the
    method's own miss and is not a warning."""
    lost = [(count, what) for count, what in (
        (cell.method_error_episodes, "ended in a method error"),
        (cell.diverged_episodes, "diverged")) if count]
    notes = []
    if lost:  # "20 of 20 episodes ended in a method error, 1 diverged (...)"
        (count, what), *rest = lost
        notes.append(", ".join([f"{count} of {cell.episodes} episodes {what}",
                                *(f"{n} {w}" for n, w in rest)]) + " (scored as failed steps)")
    if cell.untrained:
        notes.append(UNTRAINED_NOTE)
    return tuple(notes)


class _Context:
    """What building the cells of one table gathers for its footnotes."""

    def __init__(self) -> None:
        self.provenances: dict[str, str] = {}  # provenance -> marker
        self.interval_notes: set[str] = set()


def _interval(cell: MeasuredCell, interval: str | None, context: _Context
              ) -> tuple[float, float] | None:
    if interval is None or cell.value is None:
        return None
    if interval == "wilson":
        bounds = wilson_interval(cell.successes, cell.trials)
    else:
        if cell.outcomes is None:
            context.interval_notes.add(cell.outcomes_note or f"no records in {cell.source}")
            return None
        bounds = bootstrap_interval(list(cell.outcomes.values()))
    return None if bounds is None else (100 * bounds[0], 100 * bounds[1])


def _value_cell(cell: MeasuredCell, options: TableOptions, context: _Context) -> Cell:
    provenance = _provenance(cell)
    marker = context.provenances.setdefault(provenance, _letter(len(context.provenances)))
    count = RATE_TRIALS[options.rate].replace("_", " ")
    note = f"{cell.source}; {provenance}; {cell.successes} of {cell.trials} {count}"
    flags = tuple(Flag("", text) for text in cell_warnings(cell))  # keys: `_flag_keys`
    return Cell(value=None if cell.value is None else 100 * cell.value,
                interval=_interval(cell, options.interval, context), marker=marker, note=note,
                flags=flags, ranked=not flags)


def _compare_cell(index: dict, pair: tuple[str, str], split: str, column: _Column,
                  layout: str) -> Cell:
    if column.band != "measured":
        return Cell(state=BLANK)
    a, b = (_measured_cell(index, m, split, column, layout) for m in pair)
    if a is None or b is None:
        return Cell(state=MISSING, note="a run of one of the two methods is missing")
    if a.outcomes is None or b.outcomes is None:
        return Cell(state=MISSING, note=a.outcomes_note or b.outcomes_note)
    if a.preset != b.preset:
        return Cell(state=MISSING, note=f"presets differ ({a.preset}, {b.preset})")
    if a.physics != b.physics:
        return Cell(state=MISSING, note=f"physics differ ({a.physics}, {b.physics})")
    difference = paired_difference(a.outcomes, b.outcomes)
    if difference.value is None:
        return Cell(state=MISSING, note=f"{difference.pairs} paired episodes with trials")
    interval = difference.interval
    # shown, with the warnings of both runs: errors count as failed steps in the difference
    # as in the rates, and a difference row is never ranked anyway
    flags = tuple(Flag("", text) for text in dict.fromkeys(cell_warnings(a)
                                                          + cell_warnings(b)))
    return Cell(value=100 * difference.value, text=f"{100 * difference.value:+.1f}",
                interval=None if interval is None else (100 * interval[0], 100 * interval[1]),
                note=f"{difference.pairs} paired episodes; {a.source} vs {b.source}",
                flags=flags, ranked=False)


def _caption(options: TableOptions, learned: bool) -> str:
    head = ("Unimanual success rates (%)" if options.layout == "table1"
            else f"Ablations: success rates (%) with {TABLE4_DEMOS} demonstrations per task")
    parts = [f"{head}; rate: {RATE_CAPTIONS[options.rate]}.",
             "Best per column and split in bold" + (
                 ", second best underlined" if options.layout == "table1" else "")
             + "; the oracle, the floors and differences are not ranked."]
    if options.interval is not None:
        parts.append(f"Brackets: {CAPTIONS[options.interval]}.")
    if options.layout == "table1" and not learned:
        parts.append("Scripted methods learn from no demonstrations (column: any).")
    elif options.layout == "table1":
        parts.append("Scripted methods learn from no demonstrations: their value is "
                     "repeated under every number of demonstrations.")
    if options.published is not None:
        parts.append("Published columns are the BiFold paper's numbers, measured in "
                     "SoftGym (NVIDIA FleX), another simulator: not targets for PyBullet.")
    return " ".join(parts)


def row_title(method: str, cells: list[MeasuredCell]) -> str:
    """The method's title, and, when every run of it in the table was trained with one
    method preset, that preset and what it lacks (`Method.preset_notes`): "BiFold (small:
    CPU, vision from scratch)", so that a CPU preset is not read as the paper's model."""
    title = METHOD_TITLES.get(method, method)
    presets = {c.method_preset for c in cells if c.method == method and c.learned}
    if len(presets) != 1 or None in presets:
        return title
    (preset,) = presets
    note = preset_note(method, preset)
    return f"{title} ({preset}: {note})" if note else f"{title} ({preset})"


def preset_note(method: str, preset: str) -> str:
    """What `preset` of `method` lacks, as the method declares it; "" for a method that
    is not installed here or says nothing."""
    from harness.methods.registry import get_method

    try:
        return str(get_method(method).preset_notes.get(preset, ""))
    except (ValueError, KeyError, ImportError):
        return ""


def results_table(cells: list[MeasuredCell], options: TableOptions) -> Table:
    """Table I or Table IV of measured cells (and published ones), as a generic Table."""
    validate_rate(options.rate)
    validate_layout(options.layout)
    if options.layout not in UNIMANUAL_LAYOUTS:
        raise ValueError(f"layout {options.layout!r} is a bimanual table "
                         "(harness/report/table_bimanual.py); results_table makes "
                         f"{', '.join(UNIMANUAL_LAYOUTS)}")
    if options.interval is not None:
        validate_interval(options.interval)
    index = {(c.method, c.task, c.split, c.demos, c.learned): c for c in cells}
    learned = any(c.learned for c in cells)
    columns = _columns(cells, options)
    methods = _methods(cells, options)
    pairs = compare_pairs(options, cells, methods)
    context = _Context()
    groups = []
    for split in SPLIT_ORDER:
        rows = []
        for method in methods:
            row_cells = []
            for column in columns:
                if column.band == "published":
                    row_cells.append(_published_cell(options, method, split, column))
                elif (split in NOT_APPLICABLE_SPLITS.get(method, ())
                      or (method, column.task, split) in options.not_applicable):
                    row_cells.append(Cell(state=NOT_APPLICABLE))
                elif (found := _measured_cell(index, method, split, column,
                                              options.layout)) is None:
                    row_cells.append(Cell(state=MISSING))
                else:
                    row_cells.append(_value_cell(found, options, context))
            reference = method in REFERENCES or method in FLOORS
            first_reference = reference and bool(rows) and all(r.ranked for r in rows)
            rows.append(Row(row_title(method, cells), tuple(row_cells),
                            ranked=not reference, rule_above=first_reference))
        for number, (a, b) in enumerate(pairs):
            rows.append(Row(f"{a} - {b} (paired)", tuple(
                _compare_cell(index, (a, b), split, column, options.layout)
                for column in columns), ranked=False, rule_above=number == 0))
        groups.append(RowGroup(SPLIT_GROUP_TITLES[split], tuple(rows)))
    # warnings take the letters after the provenance ones, which keep theirs (none are
    # shown when one footnote gives the provenance of every cell)
    keyed, warned = _flag_keys(groups, first=0 if len(context.provenances) == 1
                               else len(context.provenances))
    table = Table(caption=_caption(options, learned),
                  stub="Method / Task" + (" / demos" if options.layout == "table1" else ""),
                  columns=tuple(Column(_column_path(c, options, learned)) for c in columns),
                  groups=keyed,
                  footnotes=_footnotes(context, options, warned, pairs),
                  label="tab:" + options.layout)
    if len(context.provenances) == 1:  # one footnote says it for every cell
        table = _without_markers(table)
    return emphasise(table, second=options.layout == "table1")


def _letter(index: int) -> str:
    """a, b, ..., z, aa, ab, ...: footnote keys past 26 stay letters."""
    text = ""
    index += 1
    while index:
        index, rest = divmod(index - 1, 26)
        text = chr(ord("a") + rest) + text
    return text


def _flag_keys(groups: list[RowGroup], first: int
               ) -> tuple[tuple[RowGroup, ...], dict[str, str]]:
    """Give each distinct warning a letter from the `first`th on, in the order the cells
    are read; the groups with their flags keyed, and warning text -> letter."""
    keys: dict[str, str] = {}
    for group in groups:
        for row in group.rows:
            for cell in row.cells:
                for flag in cell.flags:
                    keys.setdefault(flag.text, _letter(first + len(keys)))

    def keyed(cell: Cell) -> Cell:
        if not cell.flags:
            return cell
        return replace(cell, flags=tuple(Flag(keys[f.text], f.text) for f in cell.flags))

    return tuple(replace(g, rows=tuple(replace(r, cells=tuple(keyed(c) for c in r.cells))
                                       for r in g.rows)) for g in groups), keys


def _without_markers(table: Table) -> Table:
    groups = tuple(replace(g, rows=tuple(replace(r, cells=tuple(replace(c, marker=None)
                                                                for c in r.cells))
                                         for r in g.rows)) for g in table.groups)
    return replace(table, groups=groups)


def _footnotes(context: _Context, options: TableOptions, warned: dict[str, str],
               pairs: list[tuple[str, str]]) -> tuple[str, ...]:
    notes = [f"{MISSING_TEXT}: no run found (missing, not zero); {NOT_APPLICABLE_TEXT}: the "
             "method does not apply."]
    if len(context.provenances) == 1:
        notes.append(f"All measured cells: {next(iter(context.provenances))}.")
    else:
        notes += [f"{marker}: {text}." for text, marker in context.provenances.items()]
    notes += [f"{key}: {text}; not ranked." for text, key in warned.items()]
    notes += [f"{note}." for note in options.dropped]
    if pairs:
        paired = CAPTIONS["bootstrap"].replace("over episodes", "over episode pairs")
        names = "; ".join(f"{a} - {b}" for a, b in pairs)
        notes.append(f"{names}: difference in points over the episodes both were scored "
                     f"on, with {paired}.")
    notes += [f"No interval: {note}." for note in sorted(context.interval_notes)]
    return tuple(notes)
