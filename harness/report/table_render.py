"""One table model and its LaTeX, Markdown and CSV renderers.

A layout (harness.report.tables: Table I, Table IV; later the bimanual tables) builds a `Table`
and knows nothing of output formats; a renderer knows nothing of splits, tasks or rates.
Columns are paths of header labels (("Corner", "100"), or ("published, SoftGym",
"Corner", "100")): adjacent columns that share a prefix share a spanning header, so a
two- or three-level header needs no special case. Rows come in titled groups (the paper's
"Seen instructions" bands); a row may start a new section (a rule above it), and may be
left out of the best/second-best ranking (the oracle, the floors, differences).

A cell is a value with an optional interval, or `missing` (no run: never shown as zero),
`not_applicable` (`--`: the method does not apply), or `blank` (nothing to say, e.g. a
published column for a method the paper does not list). A cell may carry flags, footnoted
warnings about its number (a layout decides what they mean, e.g. method errors); a cell
with `ranked` False is shown but, like an unranked row, never emphasised.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

VALUE, MISSING, NOT_APPLICABLE, BLANK = "value", "missing", "not_applicable", "blank"
MISSING_TEXT = "?"
NOT_APPLICABLE_TEXT = "--"


@dataclass(frozen=True)
class Flag:
    """A footnoted warning on a cell: its footnote key, and the footnote's text (which CSV,
    having no footnotes, writes beside the cell)."""

    key: str
    text: str


@dataclass(frozen=True)
class Cell:
    state: str = VALUE
    value: float | None = None  # in display units (percent for rates)
    interval: tuple[float, float] | None = None
    text: str | None = None  # replaces the formatted value (e.g. a signed difference)
    emphasis: str | None = None  # "best" or "second", set by `emphasise`
    marker: str | None = None  # a footnote key (provenance)
    note: str | None = None  # provenance in words, for CSV
    flags: tuple[Flag, ...] = ()  # shown after the marker, in every format
    ranked: bool = True  # False: never best or second, whatever its value


@dataclass(frozen=True)
class Column:
    path: tuple[str, ...]
    higher_is_better: bool | None = True  # None: not ranked


@dataclass(frozen=True)
class Row:
    label: str
    cells: tuple[Cell, ...]
    ranked: bool = True
    rule_above: bool = False


@dataclass(frozen=True)
class RowGroup:
    title: str | None
    rows: tuple[Row, ...]


@dataclass(frozen=True)
class Table:
    caption: str
    stub: str  # the header of the row-label column
    columns: tuple[Column, ...]
    groups: tuple[RowGroup, ...]
    footnotes: tuple[str, ...] = field(default_factory=tuple)
    decimals: int = 1
    label: str | None = None  # LaTeX \label


def _rank_key(cell: Cell, decimals: int) -> float | None:
    """Ranked on the printed number, as a reader compares them."""
    if cell.state != VALUE or cell.value is None or cell.text is not None or not cell.ranked:
        return None
    return round(cell.value, decimals)


def emphasise(table: Table, second: bool = True) -> Table:
    """Bold the best value of each column within each row group and underline the second.

    Competition ranking, as the paper's Table I: every value tied for first is bold; the
    second best is underlined only when the first is not tied (three methods at 100.0 leave
    nothing second). Rows and cells with `ranked` False are neither ranked nor emphasised:
    they take no place, so the best ranked value below them is still the best."""
    groups = []
    for group in table.groups:
        rows = [list(row.cells) for row in group.rows]
        for j, column in enumerate(table.columns):
            if column.higher_is_better is None:
                continue
            sign = 1 if column.higher_is_better else -1
            scored = [(i, key) for i, row in enumerate(group.rows)
                      if row.ranked and (key := _rank_key(row.cells[j], table.decimals))
                      is not None]
            values = sorted({sign * key for _, key in scored}, reverse=True)
            if not values:
                continue
            best = [i for i, key in scored if sign * key == values[0]]
            for i in best:
                rows[i][j] = replace(rows[i][j], emphasis="best")
            if second and len(best) == 1 and len(values) > 1:
                for i, key in scored:
                    if sign * key == values[1]:
                        rows[i][j] = replace(rows[i][j], emphasis="second")
        emphasised = tuple(replace(row, cells=tuple(cells))
                           for row, cells in zip(group.rows, rows, strict=True))
        groups.append(replace(group, rows=emphasised))
    return replace(table, groups=tuple(groups))


def _number(value: float, decimals: int) -> str:
    return f"{value:.{decimals}f}"


def _plain(cell: Cell, decimals: int) -> str:
    """The cell's text without emphasis: value, then its interval in brackets."""
    if cell.state == MISSING:
        return MISSING_TEXT
    if cell.state == NOT_APPLICABLE:
        return NOT_APPLICABLE_TEXT
    if cell.state == BLANK:
        return ""
    text = cell.text if cell.text is not None else (
        MISSING_TEXT if cell.value is None else _number(cell.value, decimals))
    return text


def _interval(cell: Cell, decimals: int) -> str | None:
    if cell.state != VALUE or cell.interval is None:
        return None
    low, high = cell.interval
    return f"[{_number(low, decimals)}, {_number(high, decimals)}]"


def _spans(columns: Sequence[Column], level: int) -> list[tuple[str, int, int]]:
    """(label, first column, width) of the header row `level`: equal adjacent prefixes
    merge; a column whose path is shorter than `level` + 1 gets an empty label."""
    spans: list[tuple[str, int, int]] = []
    for j, column in enumerate(columns):
        prefix = column.path[:level + 1]
        label = column.path[level] if level < len(column.path) else ""
        if spans and spans[-1][0] == label and columns[spans[-1][1]].path[:level + 1] == prefix:
            text, first, width = spans[-1]
            spans[-1] = (text, first, width + 1)
        else:
            spans.append((label, j, 1))
    return spans


def _levels(table: Table) -> int:
    return max((len(c.path) for c in table.columns), default=1)


# ---- LaTeX --------------------------------------------------------------------------------

_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                  "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                  "^": r"\textasciicircum{}"}


def latex_escape(text: str) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)


@dataclass(frozen=True)
class _Markup:
    """How one output format spells a cell's parts (format strings over `{}`)."""

    escape: Callable[[str], str]
    best: str
    second: str
    interval: str
    marker: str


def _marked_cell(cell: Cell, decimals: int, markup: _Markup) -> str:
    text = markup.escape(_plain(cell, decimals))
    if cell.emphasis == "best":
        text = markup.best.format(text)
    elif cell.emphasis == "second":
        text = markup.second.format(text)
    interval = _interval(cell, decimals)
    if interval is not None:
        text += markup.interval.format(interval)
    keys = [key for key in (cell.marker, *(f.key for f in cell.flags)) if key]
    if keys:
        text += markup.marker.format(markup.escape(",".join(keys)))
    return text


_LATEX = _Markup(escape=latex_escape, best=r"\textbf{{{}}}", second=r"\underline{{{}}}",
                 interval=r"\,{{\scriptsize {}}}", marker=r"\textsuperscript{{{}}}")


def _latex_cell(cell: Cell, decimals: int) -> str:
    return _marked_cell(cell, decimals, _LATEX)


def render_latex(table: Table, document: bool = True) -> str:
    """A booktabs table; with `document`, wrapped in a minimal article that compiles as is
    with pdflatex (booktabs and graphicx only), so the output can be checked by itself."""
    width = len(table.columns) + 1
    lines = [r"\begin{table*}[t]", r"\centering", r"\small",
             rf"\caption{{{latex_escape(table.caption)}}}"]
    if table.label:
        lines.append(rf"\label{{{latex_escape(table.label)}}}")
    lines += [r"\resizebox{\linewidth}{!}{%", rf"\begin{{tabular}}{{l{'c' * len(table.columns)}}}",
              r"\toprule"]
    levels = _levels(table)
    for level in range(levels):
        parts = [latex_escape(table.stub) if level == levels - 1 else ""]
        rules = []
        for label, first, span in _spans(table.columns, level):
            text = latex_escape(label)
            parts.append(text if span == 1 else rf"\multicolumn{{{span}}}{{c}}{{{text}}}")
            if level < levels - 1 and label:
                rules.append(rf"\cmidrule(lr){{{first + 2}-{first + span + 1}}}")
        lines.append(" & ".join(parts) + r" \\")
        if rules:
            lines.append(" ".join(rules))
    for group in table.groups:
        lines.append(r"\midrule")
        if group.title:
            lines.append(rf"\multicolumn{{{width}}}{{c}}{{\textbf{{{latex_escape(group.title)}}}}}"
                         r" \\")
            lines.append(r"\midrule")
        for row in group.rows:
            if row.rule_above:
                lines.append(r"\midrule")
            cells = [latex_escape(row.label), *(_latex_cell(c, table.decimals) for c in row.cells)]
            lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", "}"]
    if table.footnotes:
        lines.append(r"\par\smallskip\footnotesize")
        lines += [latex_escape(note) + r"\par" for note in table.footnotes]
    lines.append(r"\end{table*}")
    body = "\n".join(lines)
    if not document:
        return body
    return "\n".join([r"\documentclass{article}", r"\usepackage{booktabs}",
                      r"\usepackage{graphicx}", r"\begin{document}", body, r"\end{document}"])


# ---- Markdown -----------------------------------------------------------------------------

def _markdown_escape(text: str) -> str:
    return text.replace("|", r"\|")


_MARKDOWN = _Markup(escape=_markdown_escape, best="**{}**", second="<ins>{}</ins>",
                    interval=" {}", marker="<sup>{}</sup>")


def _markdown_cell(cell: Cell, decimals: int) -> str:
    return _marked_cell(cell, decimals, _MARKDOWN)


def render_markdown(table: Table) -> str:
    """A pipe table: one header row (the column paths joined), the row groups as bold
    rows, then the caption and footnotes as plain lines under it."""
    head = [table.stub, *(" ".join(c.path) for c in table.columns)]
    lines = ["| " + " | ".join(_markdown_escape(h) for h in head) + " |",
             "|---|" + "---:|" * len(table.columns)]
    for group in table.groups:
        if group.title:
            lines.append(f"| **{_markdown_escape(group.title)}** |" + " |" * len(table.columns))
        for row in group.rows:
            cells = [_markdown_escape(row.label),
                     *(_markdown_cell(c, table.decimals) for c in row.cells)]
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", table.caption]
    lines += [f"- {note}" for note in table.footnotes]
    return "\n".join(lines)


# ---- CSV ----------------------------------------------------------------------------------

CSV_FIELDS = ("group", "row", "column", "state", "value", "ci_low", "ci_high", "text",
              "emphasis", "provenance", "flags")


def render_csv(table: Table) -> str:
    """One line per cell (a tidy table): every cell with its state, interval, emphasis and
    the runs it came from, for spreadsheets and scripts; the caption is not repeated. CSV
    has no footnotes, so `flags` holds each flag's in full ("key: text", joined by " | ")."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_FIELDS)
    for group in table.groups:
        for row in group.rows:
            for column, cell in zip(table.columns, row.cells, strict=True):
                low, high = cell.interval if cell.interval is not None else ("", "")
                value = "" if cell.value is None else cell.value
                writer.writerow([group.title or "", row.label, " ".join(column.path),
                                 cell.state, value, low, high, cell.text or "",
                                 cell.emphasis or "", cell.note or "",
                                 " | ".join(f"{f.key}: {f.text}" for f in cell.flags)])
    return out.getvalue().rstrip("\n")


RENDERERS = {"markdown": render_markdown, "latex": render_latex, "csv": render_csv}
FORMATS = tuple(RENDERERS)


def render(table: Table, fmt: str) -> str:
    if fmt not in RENDERERS:
        raise ValueError(f"unknown format {fmt!r}; valid formats: {', '.join(FORMATS)}")
    return RENDERERS[fmt](table)
