"""Append-only episode records and atomic files: finished work is never lost, nor forged.

Each finished episode is one JSON line, flushed and fsync'ed before the next one starts.
A run killed midway leaves at most one torn last line: it has no trailing newline, because
the newline is the last byte of every record. `repair_torn_tail` cuts such a fragment off
before a resumed run appends, so the redone record starts on a line of its own instead of
being glued to the fragment (which would make it unreadable and silently drop an episode).

Every other line must be a well-formed episode record: anything else (a line that is not
JSON, JSON of another shape, bytes that are not UTF-8) is a `RecordsError` naming the file
and line, never skipped, because a skipped record is a summary that is silently wrong.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from harness.atomic_files import atomic_write

# What `summarise` reads from a record and from each of its steps.
RECORD_KEYS = {"split": str, "episode": int, "status": str, "steps": list}
STEP_KEYS = {"method_acts": bool, "success": bool}


class RecordsError(ValueError):
    """A records file holds something that is not an episode record (one-line message)."""


def append_record(path: Path, record: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    line = json.dumps(record, sort_keys=True) + "\n"
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(line)
        handle.flush()
        os.fsync(handle.fileno())


def repair_torn_tail(path: Path) -> bool:
    """Cut a torn last line (no trailing newline) off `path`; True when one was cut."""
    if not path.exists():
        return False
    data = path.read_bytes()
    if not data or data.endswith(b"\n"):
        return False
    keep = data.rfind(b"\n") + 1
    with open(path, "r+b") as handle:
        handle.truncate(keep)
        handle.flush()
        os.fsync(handle.fileno())
    return True


def _is(value: Any, kind: type) -> bool:
    """isinstance, except that a JSON true/false is not an int."""
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)


def _check_record(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise RecordsError(f"{where} is a JSON {type(value).__name__}, not an episode record")
    for key, kind in RECORD_KEYS.items():
        if not _is(value.get(key), kind):
            raise RecordsError(f"{where} is not an episode record: '{key}' is missing or not "
                               f"a {kind.__name__}")
    for i, step in enumerate(value["steps"]):
        if not isinstance(step, dict) or any(
                not _is(step.get(k), kind) for k, kind in STEP_KEYS.items()):
            raise RecordsError(f"{where} is not an episode record: step {i} lacks "
                               f"{' / '.join(STEP_KEYS)}")
        error = step.get("error_m")
        if error is not None and (isinstance(error, bool)
                                  or not isinstance(error, (int, float))):
            raise RecordsError(f"{where} is not an episode record: step {i} error_m is "
                               f"{error!r}")
    return value


def read_records(path: Path) -> list[dict[str, Any]]:
    """Every record of `path`; a torn last line (killed mid-write) is left out.

    RecordsError for anything else that is not a record, naming the file and the line.
    """
    if not path.exists():
        return []
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise RecordsError(f"{path} is not UTF-8 text (line {line}, byte {err.start}); it is "
                           "not a records file of this harness") from err
    lines = text.split("\n")
    lines.pop()  # "" when the file ends with a newline; otherwise the torn last line
    records = []
    for number, line in enumerate(lines, start=1):
        where = f"{path} line {number}"
        try:
            value = json.loads(line)
        except json.JSONDecodeError as err:
            raise RecordsError(f"{where} is not JSON ({err.msg}); delete the file or choose "
                               "another --out") from err
        records.append(_check_record(value, where))
    return records


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON through a temporary file and a rename, so readers never see half a file."""
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    with atomic_write(path) as handle:
        handle.write(text.encode("utf-8"))
