"""Append-only episode records and atomic files: finished work is never lost.

Each finished episode is one JSON line, flushed and fsync'ed before the next one starts;
a run killed midway leaves at most one torn last line, which `read_records` skips, so a
rerun resumes exactly where the last complete record ends.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from harness.atomic_files import atomic_write


def append_record(path: Path, record: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    line = json.dumps(record, sort_keys=True) + "\n"
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(line)
        handle.flush()
        os.fsync(handle.fileno())


def read_records(path: Path) -> list[dict[str, Any]]:
    """All complete records; a torn trailing line (killed mid-write) is ignored."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON through a temporary file and a rename, so readers never see half a file."""
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    with atomic_write(path) as handle:
        handle.write(text.encode("utf-8"))
