"""Result rows and tables in the layout of the paper's Table I (success %, per split)."""

from __future__ import annotations

from harness.metrics import DEFAULT_RATE, RATES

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


def summary_row(summary: dict, rate: str = DEFAULT_RATE) -> str:
    """One Markdown row: method, task, then the chosen rate and mean error per split."""
    validate_rate(rate)
    cells = [summary["method"], summary["task"]]
    for split, stats in summary["splits"].items():
        error = stats["mean_error_m"]
        error_text = "n/a" if error is None else f"{1000 * error:.1f} mm"
        count, unit = _RATE_BASIS[rate]
        cells.append(f"{SPLIT_TITLES.get(split, split)} {_percent(stats[rate])} "
                     f"({stats[count]} {unit}, err {error_text})")
    return "| " + " | ".join(cells) + " |"


def markdown_table(summaries: list[dict], rate: str = DEFAULT_RATE) -> str:
    """Rows of method x task, one column per split, each cell `rate (method-step rate)`.

    The method-step rate sits beside the paper's all-step rate because the two differ most
    where the oracle performs many of the steps (ut), which is where readers misread them.
    """
    validate_rate(rate)
    splits = list(dict.fromkeys(s for summary in summaries for s in summary["splits"]))
    head = ["method", "task", *(SPLIT_TITLES.get(s, s) for s in splits)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for summary in summaries:
        cells = [summary["method"], summary["task"]]
        for split in splits:
            stats = summary["splits"].get(split)
            if stats is None:
                cells.append("")
                continue
            cells.append(f"{_percent(stats[rate])} ({_percent(stats['method_step_success_rate'])})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
