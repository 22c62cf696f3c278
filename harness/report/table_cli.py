"""`harness table`: the summaries under results/ (or the paths given) as Table I or IV, or
the bimanual tables II (image_metrics.json files) and III (harness/report/table_bimanual.py).

Lives apart from harness.cli so that the command's options are checked and its inputs
read here, and cli.py only parses and dispatches.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from harness.report.intervals import validate_interval
from harness.report.table_bimanual import (
    IMAGE_METRICS,
    TASK_PREFIX,
    is_bimanual_layout,
    load_table2_rows,
    table2,
    table3,
)
from harness.report.table_data import (
    dropped_notes,
    load_cells_and_dropped,
    load_not_applicable,
    validate_pick,
)
from harness.report.table_render import FORMATS, render
from harness.report.tables import (
    UNIMANUAL_LAYOUTS,
    TableOptions,
    results_table,
    validate_layout,
    validate_rate,
)

RESULTS = Path("results")
PUBLISHED = "published-results.json"


def _published(results: Path) -> dict:
    """The copy of the paper's numbers in results/ (here, else beside this package)."""
    for path in (results / PUBLISHED, Path(__file__).resolve().parents[2] / RESULTS / PUBLISHED):
        if path.is_file():
            return json.loads(path.read_text(encoding="utf-8"))
    raise ValueError(f"--published needs {results / PUBLISHED} (a copy of the paper's tables)")


def _inputs(paths: list[Path]) -> list[Path]:
    if paths:
        return paths
    if not RESULTS.is_dir():
        raise ValueError(f"no {RESULTS}/ directory here; run from the repository root or give "
                         "summary.json paths")
    return [RESULTS]


def table_text(args: argparse.Namespace) -> str:
    """The rendered table of the parsed `harness table` arguments."""
    if args.format not in FORMATS:
        raise ValueError(f"unknown format {args.format!r}; valid formats: {', '.join(FORMATS)}")
    validate_rate(args.rate)
    validate_layout(args.layout)
    if args.ci is not None:
        validate_interval(args.ci)
    compare = tuple(tuple(pair) for pair in args.compare) if args.compare else None
    if is_bimanual_layout(args.layout):
        return _bimanual_text(args, compare)
    cells, dropped = load_cells_and_dropped(
        _inputs(list(args.paths)), args.rate,
        with_outcomes=args.ci == "bootstrap" or compare is not None, pick=args.pick)
    not_applicable = load_not_applicable(_inputs(list(args.paths)))
    published = _published(RESULTS) if args.published else None
    if not cells and not not_applicable and published is None:
        raise ValueError("no summary.json found in "
                         f"{', '.join(str(p) for p in _inputs(list(args.paths)))}")
    options = TableOptions(layout=args.layout, rate=args.rate, interval=args.ci,
                           floors=args.floors, dropped=dropped_notes(dropped),
                           published=published, compare=compare,
                           not_applicable=not_applicable)
    return render(results_table(cells, options), args.format)


def _bimanual_text(args: argparse.Namespace, compare: tuple | None) -> str:
    """Table II (image_metrics.json files) or Table III (bimanual runs), rendered."""
    if compare is not None:
        raise ValueError(f"--compare is for the layouts {', '.join(UNIMANUAL_LAYOUTS)} "
                         f"(got --layout {args.layout})")
    validate_pick(args.pick)
    paths = _inputs(list(args.paths))
    published = _published(RESULTS) if args.published else None
    if args.layout == "table2":
        results, dropped = load_table2_rows(paths, args.pick)
        if not results and published is None and not args.floors:
            raise ValueError(f"no {IMAGE_METRICS} found in {', '.join(map(str, paths))} "
                             "(benchmarks/image_metrics.py writes one into a checkpoint)")
        options = TableOptions(layout=args.layout, rate=args.rate, interval=args.ci,
                               floors=args.floors, dropped=dropped, published=published)
        return render(table2(results, options), args.format)
    cells, runs_dropped = load_cells_and_dropped(paths, args.rate,
                                                 with_outcomes=args.ci == "bootstrap",
                                                 pick=args.pick)
    cells = [c for c in cells if c.task.startswith(TASK_PREFIX)]
    not_applicable = frozenset(k for k in load_not_applicable(paths)
                               if k[1].startswith(TASK_PREFIX))
    if not cells and not not_applicable and published is None:
        raise ValueError(f"no summary.json of a bimanual task ({TASK_PREFIX}*) found in "
                         f"{', '.join(map(str, paths))}")
    options = TableOptions(layout=args.layout, rate=args.rate, interval=args.ci,
                           floors=args.floors, published=published,
                           dropped=dropped_notes([r for r in runs_dropped
                                                  if r.task.startswith(TASK_PREFIX)]),
                           not_applicable=not_applicable)
    return render(table3(cells, options), args.format)


def cmd_table(args: argparse.Namespace) -> str:
    """Print the table, or write it to --out; ValueError (one line) for a bad option."""
    text = table_text(args)
    if args.out is not None:
        Path(args.out).write_text(text + "\n", encoding="utf-8")
        print(f"table: {args.out}", file=sys.stderr)
    else:
        print(text)
    return text
