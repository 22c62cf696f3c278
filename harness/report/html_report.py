"""`harness report`'s page: one static HTML file of a results directory, images beside it.

Everything on it is made by the code the other commands use, so the page and the commands
never disagree: Table I is `harness table --floors --ci --published` (harness/report/tables.py,
rendered by harness/report/table_html.py), the chart is `harness chart`'s
(harness/report/charts.py), the GIFs are `harness render --format gif --heatmaps`'s
(harness/report/report_gifs.py), and the provenance is what the runs' files record
(harness/report/provenance.py).

The page must open offline and be committable: it loads no script, font or stylesheet
from anywhere, and every image is a file beside it named by a relative path. The HTML is
built with `html.escape` rather than a template engine: the page is a handful of fixed
sections, and Jinja2 is not a dependency of the harness (it arrives only with torch, in
the `learning` extra), so plain escaping keeps `harness report` in the base install.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from dataclasses import dataclass
from html import escape
from pathlib import Path

from harness.report.provenance import RunProvenance, Training
from harness.report.report_gifs import GifCell
from harness.report.tables import FLOORS, METHOD_TITLES, PAPER_ORDER, REFERENCES, TASK_TITLES
from tasks.registry import list_tasks

CHART = "chart.png"
PAGE = "index.html"
SPLIT_TITLES = {"si": "Seen instructions (si)", "usi": "Unseen instructions (usi)",
                "ut": "Unseen tasks (ut)"}
STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1500px; color: #222;
       padding: 0 1em; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; }
table { border-collapse: collapse; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.45em; text-align: right;
         vertical-align: top; }
th[scope=row], td.text { text-align: left; }
tr.group th { background: #eee; text-align: center; }
tr.rule > * { border-top: 2px solid #888; }
tr.unranked th[scope=row] { font-style: italic; }
.ci { color: #666; font-size: 0.85em; white-space: nowrap; }
figcaption { font-size: 0.8em; color: #444; max-width: 1100px; }
table.gifs { width: 100%; table-layout: fixed; }
table.gifs th[scope=row], table.gifs th:first-child { width: 9em; }
table.gifs td { text-align: center; }
table.gifs th[scope=col] { text-align: center; }
table.gifs img { max-width: 100%; height: auto; }
.note { color: #a33; font-size: 0.85em; }
code { font-size: 0.9em; }
"""


@dataclass(frozen=True)
class ReportPage:
    """What the page shows; each part already made by its own module."""

    title: str
    command: str  # the command line that made the page
    table_html: str
    table_note: str | None  # e.g. why the published columns are missing
    chart: str | None  # relative path of the chart image (None: `chart_note` says why)
    chart_note: str | None
    gifs: list[GifCell]
    gif_choice: str
    runs: list[RunProvenance]
    trainings: list[Training]
    version: str


def _method_order(methods: set[str]) -> list[str]:
    paper = [m for m in PAPER_ORDER["table1"] if m in methods]
    tail = [m for m in (*REFERENCES, *FLOORS) if m in methods]
    return paper + sorted(methods - set(paper) - set(tail)) + tail


def _task_order(tasks: set[str]) -> list[str]:
    known = [t for t in list_tasks() if t in tasks]
    return known + sorted(tasks - set(known))


def _title(method: str) -> str:
    return escape(METHOD_TITLES.get(method, method))


def _row_title(label: str, method: str) -> str:
    """The table's name for the method, and the run's training after it (`run_label`)."""
    return escape(METHOD_TITLES.get(method, method) + label[len(method):])


def gif_section(cells: Sequence[GifCell], choice: str) -> str:
    """Per split a grid: runs down, tasks across, a GIF (or why none) in each cell."""
    if choice == "none":
        return "<p>No rollouts drawn (<code>--gifs none</code>).</p>"
    if not cells:
        return "<p>No runs to draw.</p>"
    index = {(c.label, c.task, c.split): c for c in cells}
    methods = _method_order({c.method for c in cells})
    rows_order = sorted({(c.method, c.label) for c in cells},
                        key=lambda ml: (methods.index(ml[0]), ml[1]))
    tasks = _task_order({c.task for c in cells})
    splits = [s for s in SPLIT_TITLES if any(c.split == s for c in cells)]
    parts = []
    for split in splits:
        head = "".join(f'<th scope="col">{escape(TASK_TITLES.get(t, t))}</th>' for t in tasks)
        rows = []
        for method, label in rows_order:
            if not any(index.get((label, t, split)) for t in tasks):
                continue
            tds = "".join(f"<td>{_gif_cell(index.get((label, t, split)))}</td>" for t in tasks)
            rows.append(f'<tr><th scope="row">{_row_title(label, method)}</th>{tds}</tr>')
        parts.append(f"<h3>{escape(SPLIT_TITLES[split])}</h3>\n<table class=\"gifs\">"
                     f'<thead><tr><th scope="col">Run</th>{head}</tr></thead>\n<tbody>'
                     + "\n".join(rows) + "</tbody></table>")
    return "\n".join(parts)


def _gif_cell(cell: GifCell | None) -> str:
    if cell is None:
        return ""
    if cell.path is None:
        return f'<span class="note">{escape(cell.note)}</span>'
    alt = f"{cell.label} on {cell.task} {cell.split}: {cell.note}"
    source = escape(cell.path, quote=True)
    return (f'<a href="{source}"><img src="{source}" alt="{escape(alt, quote=True)}" '
            f'loading="eager"></a><br><small>{escape(cell.note)}</small>')


def _seconds(value: float | None) -> str:
    if value is None:
        return "?"
    minutes, seconds = divmod(float(value), 60)
    return f"{int(minutes)} min {seconds:.0f} s" if minutes else f"{seconds:.1f} s"


def _relative(path: Path, root: Path) -> str:
    try:
        return str(path.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(path)


def _digest(text: str | None) -> str:
    """A dataset directory's name is its cache key: show that, not the machine's path."""
    return "?" if not text else Path(text).name


def _checkpoint(run: RunProvenance) -> str:
    if run.untrained:
        return "none (untrained)"
    if not run.checkpoint:
        return "none (scripted)"
    found = "" if run.checkpoint_found else " (not on this machine)"
    sha = f"<br>sha256 {escape(run.checkpoint_sha256[:16])}" if run.checkpoint_sha256 else ""
    return f"<code>{escape(run.checkpoint)}</code>{escape(found)}{sha}"


def _training(run: RunProvenance, root: Path) -> str:
    t = run.training
    if t is None:
        return "--" if not run.checkpoint else "no training record found"
    # an older training_timing.json kept one number, which a reuse overwrote
    # (harness/protocol/timings.py, `record_training_sitting`)
    sittings = (f" in {t.sittings} sittings" if t.sittings > 1 else
                " (the last sitting only: an older training_timing.json)" if not t.sittings
                else "")
    return (f"{escape(str(t.method_preset))} preset, {t.demos_per_task} demos/task, "
            f"{escape(_seconds(t.train_seconds))} on {escape(str(t.device))}{escape(sittings)}"
            f"<br><code>{escape(_relative(t.path, root))}</code>")


def _code(run: RunProvenance) -> str:
    versions = ", ".join(f"{k} {v}" for k, v in sorted(run.versions.items()))
    revisions = (f"sim revision {run.sim_revision or 1}, "
                 f"generator revision {run.generator_revision or 1}")
    committed = f"; results committed in {run.committed}" if run.committed else ""
    return escape(f"{versions}; {revisions}{committed}")


def provenance_section(runs: Sequence[RunProvenance], trainings: Sequence[Training],
                       root: Path) -> str:
    head = ("Run", "Method", "Task", "Splits", "Episodes (seeds)", "Preset (physics)",
            "Dataset", "Checkpoint", "Training", "Evaluation time (act mean / p95)", "Code")
    rows = []
    ordered = sorted(runs, key=lambda r: (_method_order({x.method for x in runs}).index(
        r.method), _task_order({x.task for x in runs}).index(r.task), str(r.source)))
    for run in ordered:
        seeds = (f"{len(run.seeds)} ({run.seeds[0]}-{run.seeds[-1]})" if run.seeds else "?")
        act = ("--" if run.act_seconds_mean is None
               else f"{1000 * run.act_seconds_mean:.0f} / {1000 * (run.act_seconds_p95 or 0):.0f}"
                    " ms")
        cells = [f"<code>{escape(_relative(run.source, root))}</code>", _title(run.method),
                 escape(run.task), escape(", ".join(run.splits)), escape(seeds),
                 escape(f"{run.preset} ({run.physics or '?'})"),
                 escape(_digest(run.dataset) if run.checkpoint else "--"),
                 _checkpoint(run), _training(run, root),
                 escape(f"{_seconds(run.episode_seconds_total)} ({act})"), _code(run)]
        rows.append("<tr>" + "".join(f'<td class="text">{c}</td>' for c in cells) + "</tr>")
    table = ("<table><thead><tr>" + "".join(f'<th scope="col">{h}</th>' for h in head)
             + "</tr></thead>\n<tbody>" + "\n".join(rows) + "</tbody></table>")
    if not trainings:
        return table
    train_rows = [f'<tr><td class="text"><code>{escape(_relative(t.path, root))}</code></td>'
                  f'<td class="text">{_title(t.method or "?")}</td>'
                  f'<td class="text">{escape(str(t.method_preset))}</td>'
                  f'<td class="text">{escape(_digest(t.dataset))}</td>'
                  f"<td>{t.demos_per_task}</td>"
                  f'<td class="text">{escape(_seconds(t.train_seconds))} on '
                  f"{escape(str(t.device))}"
                  f"{'' if t.sittings else ' (last sitting only)'}</td></tr>"
                  for t in trainings]
    return (table + "\n<h3>Trainings</h3>\n<table><thead><tr>"
            + "".join(f'<th scope="col">{h}</th>' for h in
                      ("Directory", "Method", "Preset", "Dataset", "Demos/task", "Time"))
            + "</tr></thead>\n<tbody>" + "\n".join(train_rows) + "</tbody></table>")


def chart_available() -> bool:
    """matplotlib is the `pictures` extra; without it the page says so instead."""
    return importlib.util.find_spec("matplotlib") is not None


def page_html(page: ReportPage, root: Path) -> str:
    """The whole page as one string."""
    if page.chart is not None:
        chart = (f'<img src="{escape(page.chart, quote=True)}" alt="Success per task and '
                 'split, one bar per run, with 95 % intervals" style="max-width:100%">')
    else:
        chart = f'<p class="note">{escape(page.chart_note or "no chart")}</p>'
    table_note = f'<p class="note">{escape(page.table_note)}</p>' if page.table_note else ""
    floors = ", ".join(escape(METHOD_TITLES.get(m, m)) for m in FLOORS)
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(page.title)}</title>", f"<style>{STYLE}</style>", "</head>", "<body>",
        f"<h1>{escape(page.title)}</h1>",
        f"<p>Made by <code>{escape(page.command)}</code> (fold-harness {escape(page.version)}) "
        f"from {len(page.runs)} runs. Every part is what the command named beside it makes "
        "from the same files.</p>",
        "<h2>Table I</h2>",
        "<p><code>harness table --floors --ci --published</code>: the measured cells with "
        "their 95 % intervals, the oracle, the floors, and the BiFold paper's published "
        f"numbers beside them. Read every number beside the floors ({floors}): a method "
        "means something only where it clears them.</p>",
        table_note, page.table_html,
        "<h2>Success per task and split</h2>", "<p><code>harness chart</code></p>", chart,
        "<h2>Rollouts</h2>",
        "<p><code>harness render --format gif --heatmaps</code> of each run's first episode "
        f"(<code>--gifs {escape(page.gif_choice)}</code>): each step's pick and place beside "
        "the oracle's in the reference episode, as each GIF's legend says.</p>",
        gif_section(page.gifs, page.gif_choice),
        "<h2>Provenance</h2>",
        "<p>From each run's summary.json, run.json and timings.json, and the training.json "
        "and training_timing.json of its training. Physics: the first 8 hex digits of the "
        "preset's physics digest, as the table's footnotes name it; dataset: the "
        "demonstrations' cache key.</p>",
        provenance_section(page.runs, page.trainings, root),
        "</body>", "</html>", ""])


def write_page(page: ReportPage, out: Path, root: Path) -> Path:
    path = out / PAGE
    path.write_text(page_html(page, root), encoding="utf-8")
    return path
