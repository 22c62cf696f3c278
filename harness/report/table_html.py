"""The table model of harness.report.table_render as an HTML table, for `harness report`.

Kept beside the LaTeX, Markdown and CSV renderers rather than among them so that the
report's page is the only thing that depends on it; it spells a cell with the same
`_marked_cell` they use, so an HTML cell reads exactly as `harness table` prints it (bold
best, underlined second, the interval, the footnote letters).
"""

from __future__ import annotations

from html import escape

from harness.report.table_render import (
    Table,
    _levels,
    _marked_cell,
    _Markup,
    _spans,
)

_HTML = _Markup(escape=escape, best="<strong>{}</strong>", second="<u>{}</u>",
                interval=' <span class="ci">{}</span>', marker="<sup>{}</sup>")


def render_html(table: Table) -> str:
    """A <table> with a header row per column level (equal adjacent labels span), a
    header row per row group, then the caption and footnotes as a <figcaption>."""
    levels = _levels(table)
    head = []
    for level in range(levels):
        stub = escape(table.stub) if level == levels - 1 else ""
        cells = [f'<th scope="col" class="stub">{stub}</th>']
        for label, _first, span in _spans(table.columns, level):
            colspan = f' colspan="{span}"' if span > 1 else ""
            cells.append(f'<th scope="col"{colspan}>{escape(label)}</th>')
        head.append("<tr>" + "".join(cells) + "</tr>")
    body = []
    width = len(table.columns) + 1
    for group in table.groups:
        if group.title:
            body.append(f'<tr class="group"><th scope="rowgroup" colspan="{width}">'
                        f"{escape(group.title)}</th></tr>")
        for row in group.rows:
            classes = " ".join(c for c in ("rule" if row.rule_above else "",
                                           "" if row.ranked else "unranked") if c)
            attribute = f' class="{classes}"' if classes else ""
            cells = [f'<th scope="row">{escape(row.label)}</th>']
            cells += [f"<td>{_marked_cell(cell, table.decimals, _HTML)}</td>"
                      for cell in row.cells]
            body.append(f"<tr{attribute}>" + "".join(cells) + "</tr>")
    notes = "".join(f"<li>{escape(note)}</li>" for note in table.footnotes)
    caption = f"<p>{escape(table.caption)}</p>" + (f"<ul>{notes}</ul>" if notes else "")
    return ('<figure class="results-table">\n<table>\n<thead>\n' + "\n".join(head)
            + "\n</thead>\n<tbody>\n" + "\n".join(body) + "\n</tbody>\n</table>\n"
            + f"<figcaption>{caption}</figcaption>\n</figure>")
