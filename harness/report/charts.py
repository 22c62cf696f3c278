"""`harness chart`: success per task and split as grouped bars, one bar per run.

Why: a table gives the numbers; a chart shows at a glance which gaps are wider than their
intervals. The cells are read exactly as `harness table` reads them
(`harness.report.table_data.load_cells`), and the error bars are the table's 95 % intervals
(`harness.report.intervals`: Wilson from summary.json, or the cluster bootstrap over the episodes
of records.jsonl), so a bar and its table cell always agree.

Layout: one subplot per split; tasks along x in the registry's order (the paper's column
order); within a task one bar per run label (the method, plus its demonstrations when it
was trained), in the legend's order and colour, each group centred on its task's tick.
A cell with no run, or whose rate has nothing to average, has no bar, never a bar of
height 0, and its group closes up. What the table marks the chart marks too: a split with method
errors or diverged episodes has a hatched bar, an untrained run is labelled so.
matplotlib is the optional extra `pictures` and is imported only when a chart is drawn.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

from harness.report.intervals import (
    CAPTIONS,
    bootstrap_interval,
    validate_interval,
    wilson_interval,
)
from harness.report.table_data import MeasuredCell, load_cells_and_dropped
from harness.report.tables import SPLIT_TITLES, validate_rate
from tasks.registry import TEST_SPLITS, list_tasks

if TYPE_CHECKING:
    from matplotlib.figure import Figure

RESULTS = Path("results")
BAR_GROUP_WIDTH = 0.8  # of the unit between two tasks
FIRST = ("oracle",)  # the reference run leads each group
LAST = ("noop", "random")  # the floors close it
HATCH = "//"  # a bar whose split lost episodes to method errors or divergences


def run_label(cell: MeasuredCell) -> str:
    """The legend entry of a cell's run: the method, and what a learner was trained on."""
    if not cell.learned:
        return cell.method
    if cell.untrained:
        return f"{cell.method} (untrained)"
    return f"{cell.method} ({cell.demos} demos)" if cell.demos is not None else (
        f"{cell.method} (checkpoint)")


def _label_order(label: str) -> tuple[int, str]:
    method = label.split(" (")[0]
    if method in FIRST:
        return 0, label
    return (2, label) if method in LAST else (1, label)


def _ordered(values: set[str], order: list[str] | tuple[str, ...]) -> list[str]:
    known = [v for v in order if v in values]
    return known + sorted(values - set(known))


def cell_interval(cell: MeasuredCell, interval: str) -> tuple[float, float] | None:
    """The cell's 95 % interval as fractions (None: no trials, or no usable records)."""
    if cell.value is None:
        return None
    if interval == "wilson":
        return wilson_interval(cell.successes, cell.trials)
    if cell.outcomes is None:
        return None
    return bootstrap_interval(list(cell.outcomes.values()))


def _pyplot_free_figure(width: float, height: float) -> Figure:
    try:
        from matplotlib.figure import Figure
    except ImportError as err:
        raise ValueError("harness chart needs matplotlib: pip install "
                         "'fold-harness[pictures]'") from err
    return Figure(figsize=(width, height), layout="constrained")


def lost_episodes(cell: MeasuredCell) -> bool:
    """Whether the split had episodes scored as failed steps for a method error or a
    divergence (harness.report.tables footnotes them and ranks none)."""
    return bool(cell.method_error_episodes or cell.diverged_episodes)


def _caption(cells: list[MeasuredCell], rate: str, interval: str, missing: int) -> str:
    presets: dict[str, set[int]] = {}
    for cell in cells:
        presets.setdefault(cell.preset, set()).add(cell.episodes)
    runs = "; ".join(f"cloth preset {preset}, {' or '.join(map(str, sorted(episodes)))} episodes "
                     "per split" for preset, episodes in sorted(presets.items()))
    parts = [f"Bars: {rate.replace('_', ' ')} (%); error bars: {CAPTIONS[interval]}.",
             f"{runs[0].upper()}{runs[1:]}."]
    if missing:
        parts.append(f"{missing} bar(s) without an interval (no usable records.jsonl).")
    if any(lost_episodes(c) for c in cells if c.value is not None):
        parts.append("Hatched: episodes of the split ended in a method error or diverged "
                     "(scored as failed steps; `harness table` gives the counts).")
    return " ".join(parts)


def _group_slots(index: dict, labels: list[str], tasks: list[str], split: str
                 ) -> list[list[int]]:
    """Per task, the labels (by position) that have a bar in `split`: a group is laid out
    from the bars it has, centred on its tick, so a task that only some runs reached
    does not sit off its label (a missing bar is a gap at the group's end, not a hole)."""
    return [[k for k, label in enumerate(labels)
             if (cell := index.get((label, task, split))) is not None
             and cell.value is not None] for task in tasks]


def bar_chart(cells: list[MeasuredCell], rate: str, interval: str) -> Figure:
    """The figure (not yet saved): one subplot per split that has cells, grouped bars."""
    validate_rate(rate)
    validate_interval(interval)
    if not cells:
        raise ValueError("no cells to chart")
    splits = _ordered({c.split for c in cells}, TEST_SPLITS)
    tasks = _ordered({c.task for c in cells}, list_tasks())
    labels = sorted({run_label(c) for c in cells}, key=_label_order)
    index = {(run_label(c), c.task, c.split): c for c in cells}
    width = BAR_GROUP_WIDTH / len(labels)
    per_split = max(3.0, 0.22 * len(tasks) * len(labels) + 0.6)
    figure = _pyplot_free_figure(1.0 + per_split * len(splits), 3.6)
    axes = figure.subplots(1, len(splits), sharey=True, squeeze=False)[0]
    colours = [f"C{i % 10}" for i in range(len(labels))]
    missing_intervals = 0
    for ax, split in zip(axes, splits, strict=True):
        slots = _group_slots(index, labels, tasks, split)
        for k, label in enumerate(labels):
            xs, heights, lows, highs, hatched = [], [], [], [], []
            for t, task in enumerate(tasks):
                cell = index.get((label, task, split))
                if cell is None or cell.value is None:
                    continue  # a gap, never a bar of height 0
                bounds = cell_interval(cell, interval)
                if bounds is None:
                    missing_intervals += 1
                    bounds = (cell.value, cell.value)
                present = slots[t]
                xs.append(t + (present.index(k) - (len(present) - 1) / 2) * width)
                heights.append(100 * cell.value)
                lows.append(max(0.0, 100 * (cell.value - bounds[0])))  # rounding
                highs.append(max(0.0, 100 * (bounds[1] - cell.value)))
                hatched.append(lost_episodes(cell))
            if not xs:
                continue
            bars = ax.bar(xs, heights, width * 0.92, color=colours[k], label=label,
                          yerr=[lows, highs], capsize=2, error_kw={"elinewidth": 1})
            for bar, hatch in zip(bars.patches, hatched, strict=True):
                if hatch:
                    bar.set_hatch(HATCH)
        ax.set_title(SPLIT_TITLES.get(split, split))
        ax.set_xticks(range(len(tasks)), tasks)
        ax.set_xlim(-0.5, len(tasks) - 0.5)  # every group its unit, none at the edge
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel(f"{rate.replace('_', ' ')} (%)")
    handles = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    figure.legend([handles[label] for label in labels if label in handles],
                  [label for label in labels if label in handles], loc="outside upper center",
                  ncols=min(len(labels), 6), frameon=False)
    caption = _caption(cells, rate, interval, missing_intervals)
    figure.text(0.5, -0.01, "\n".join(textwrap.wrap(caption, 150)), ha="center", va="top",
                fontsize=7)
    return figure


def chart_cells(paths: list[Path], rate: str, interval: str) -> list[MeasuredCell]:
    """The cells `harness table` would show for `paths` (default results/)."""
    validate_rate(rate)
    validate_interval(interval)
    if not paths:
        if not RESULTS.is_dir():
            raise ValueError(f"no {RESULTS}/ directory here; run from the repository root or "
                             "give summary.json paths")
        paths = [RESULTS]
    cells, dropped = load_cells_and_dropped(paths, rate, with_outcomes=interval == "bootstrap")
    if not cells:
        raise ValueError(f"no summary.json found in {', '.join(str(p) for p in paths)}")
    if dropped:  # the newest run of a cell wins, as in `harness table`, which footnotes them
        older = sorted({str(run.dropped) for run in dropped})
        print(f"chart: not shown, older than another run of the same cells: "
              f"{', '.join(older)}", file=sys.stderr)
    return cells


def cmd_chart(args: argparse.Namespace) -> Path:
    """Draw the chart of the parsed `harness chart` arguments and write it to --out."""
    cells = chart_cells(list(args.paths), args.rate, args.ci)
    figure = bar_chart(cells, args.rate, args.ci)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110, bbox_inches="tight")
    print(f"chart: {out}", file=sys.stderr)
    return out
