"""Result rows and tables in the layout of the paper's Table I (success %, per split)."""

from __future__ import annotations

SPLIT_TITLES = {"si": "SI", "usi": "USI", "ut": "UT"}


def summary_row(summary: dict) -> str:
    """One Markdown row: method, task, then success % and mean error per split."""
    cells = [summary["method"], summary["task"]]
    for split, stats in summary["splits"].items():
        error = stats["mean_error_m"]
        error_text = "n/a" if error is None else f"{1000 * error:.1f} mm"
        cells.append(f"{SPLIT_TITLES.get(split, split)} {100 * stats['success_rate']:.1f}% "
                     f"({stats['steps']} steps, err {error_text})")
    return "| " + " | ".join(cells) + " |"
