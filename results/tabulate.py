"""Print the Markdown table of the committed runs (README "Floors", results/README.md).

    python results/tabulate.py [--rate success_rate] [results/runs/*/summary.json ...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from harness.metrics import DEFAULT_RATE
from harness.tables import markdown_table
from tasks import list_tasks

ORDER = ("oracle", "noop", "random")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("summaries", nargs="*", type=Path)
    parser.add_argument("--rate", default=DEFAULT_RATE)
    args = parser.parse_args()
    paths = args.summaries or sorted(Path(__file__).parent.glob("runs/*/summary.json"))
    summaries = [json.loads(p.read_text()) for p in paths]
    tasks = list_tasks()

    def key(s: dict) -> tuple:
        method = ORDER.index(s["method"]) if s["method"] in ORDER else len(ORDER)
        return (tasks.index(s["task"]) if s["task"] in tasks else 99, method, s["method"])

    print(markdown_table(sorted(summaries, key=key), args.rate))


if __name__ == "__main__":
    main()
