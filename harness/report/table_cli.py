"""`harness table`: the summaries under results/ (or the paths given) as Table I or IV.

Lives apart from harness.cli so that the command's options are checked and its inputs
read here, and cli.py only parses and dispatches.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from harness.report.intervals import validate_interval
from harness.report.table_data import dropped_notes, load_cells_and_dropped, load_not_applicable
from harness.report.table_render import FORMATS, render
from harness.report.tables import TableOptions, results_table, validate_layout, validate_rate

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


def cmd_table(args: argparse.Namespace) -> str:
    """Print the table, or write it to --out; ValueError (one line) for a bad option."""
    text = table_text(args)
    if args.out is not None:
        Path(args.out).write_text(text + "\n", encoding="utf-8")
        print(f"table: {args.out}", file=sys.stderr)
    else:
        print(text)
    return text
