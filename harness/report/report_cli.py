"""`harness report RESULTS_DIR --out DIR`: the results directory as one static HTML page.

Lives apart from harness.cli, as `harness table` does (harness/report/table_cli.py), so that
cli.py only registers the command and dispatches to it. The page is harness/report/html_report.py;
this module reads the inputs, draws the chart and the GIFs, and writes the files.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from harness.protocol.metrics import DEFAULT_RATE
from harness.report.report_gifs import GIF_CHOICES

DEFAULT_GIFS = "first"  # one per method and task: --gifs all is three times the simulation


def add_parser(sub: argparse._SubParsersAction, cache: Path) -> None:
    report = sub.add_parser("report", help="one static HTML page of a results directory: "
                                           "Table I, the chart, rollout GIFs, provenance")
    report.add_argument("results", type=Path, help="a directory of runs (e.g. results/runs)")
    report.add_argument("--out", type=Path, required=True,
                        help="directory for index.html and its images")
    report.add_argument("--gifs", default=DEFAULT_GIFS,
                        help=f"rollout GIFs: {', '.join(GIF_CHOICES)} (default "
                             f"{DEFAULT_GIFS}: one per method and task, its first split; "
                             "all: one per split; cached in OUT/gifs)")
    report.add_argument("--ci", default="bootstrap",
                        help="95%% intervals of the table and the chart: bootstrap (the "
                             "default) or wilson")
    report.add_argument("--rate", default=DEFAULT_RATE, help="the rate of the table and chart "
                        "(default success_rate, the paper's)")
    report.add_argument("--cache", type=Path, default=cache,
                        help="cache of initial states the GIFs' episodes start from")
    report.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _check(args: argparse.Namespace) -> None:
    """Every option refused in one line before anything is read or drawn."""
    from harness.report.intervals import validate_interval
    from harness.report.report_gifs import validate_gifs
    from harness.report.table_data import find_summaries
    from harness.report.tables import validate_rate

    validate_gifs(args.gifs)
    validate_rate(args.rate)
    validate_interval(args.ci)
    if not args.results.is_dir():
        raise ValueError(f"{args.results}: not a directory; give a directory of runs "
                         "(e.g. results/runs)")
    if not find_summaries([args.results]):
        raise ValueError(f"no summary.json found under {args.results}")
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file; give a directory")


def _table(args: argparse.Namespace) -> tuple[str, str | None, list]:
    """Table I as `harness table --floors --ci --published` makes it, in HTML."""
    from harness.report.table_cli import RESULTS, _published
    from harness.report.table_data import load_cells, load_not_applicable
    from harness.report.table_html import render_html
    from harness.report.tables import TableOptions, results_table

    cells = load_cells([args.results], args.rate, with_outcomes=args.ci == "bootstrap")
    note = None
    try:
        published = _published(RESULTS)
    except ValueError as err:
        published, note = None, f"No published columns: {err}."
    options = TableOptions(rate=args.rate, interval=args.ci, floors=True, published=published,
                           not_applicable=load_not_applicable([args.results]))
    return render_html(results_table(cells, options)), note, cells


def _chart(cells: list, args: argparse.Namespace) -> tuple[str | None, str | None]:
    """`harness chart`'s bars beside the page; without matplotlib, a note instead."""
    from harness.report import html_report

    if not html_report.chart_available():
        return None, ("No chart: harness chart needs matplotlib "
                      "(pip install 'fold-harness[pictures]').")
    from harness.report.charts import bar_chart

    figure = bar_chart(cells, args.rate, args.ci)
    figure.savefig(args.out / html_report.CHART, dpi=90, bbox_inches="tight")
    return html_report.CHART, None


def _gif_jobs(args: argparse.Namespace) -> list:
    """Newest run first, so that where two runs cover one cell the newest is drawn."""
    from harness.report.provenance import RUN_CONFIG
    from harness.report.report_gifs import chosen_jobs, jobs_of_run
    from harness.report.table_data import find_summaries, load_summary

    summaries = sorted(find_summaries([args.results]), key=lambda p: p.stat().st_mtime,
                       reverse=True)
    jobs = []
    for path in summaries:
        try:
            run = json.loads((path.parent / RUN_CONFIG).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            run = {}
        jobs += jobs_of_run(load_summary(path), run)
    return chosen_jobs(jobs, args.gifs)


def cmd_report(args: argparse.Namespace, argv: list[str] | None = None) -> Path:
    """Write OUT/index.html (and chart.png, gifs/) of the parsed arguments."""
    import harness
    from harness.report import html_report
    from harness.report.provenance import results_provenance
    from harness.report.report_gifs import render_gifs

    _check(args)
    args.out.mkdir(parents=True, exist_ok=True)
    table, table_note, cells = _table(args)
    chart, chart_note = _chart(cells, args)
    runs, trainings = results_provenance(args.results)
    gifs = render_gifs(_gif_jobs(args), args.out, args.cache)
    command = "harness " + shlex.join(argv if argv is not None else sys.argv[1:])
    page = html_report.ReportPage(
        title=f"fold-harness report: {args.results}", command=command, table_html=table,
        table_note=table_note, chart=chart, chart_note=chart_note, gifs=gifs,
        gif_choice=args.gifs, runs=runs, trainings=trainings, version=harness.__version__)
    path = html_report.write_page(page, args.out, args.results)
    drawn = sum(1 for g in gifs if g.path)
    print(f"report: {path} ({len(runs)} runs, {drawn} of {len(gifs)} GIFs drawn)",
          file=sys.stderr)
    return path
