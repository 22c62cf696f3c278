"""Append-only episode records and atomic files: finished work is never lost, nor forged.

Each finished episode is one JSON line, flushed and fsync'ed before the next one starts.
A run killed midway leaves at most one torn last line: it has no trailing newline, because
the newline is the last byte of every record. `repair_torn_tail` cuts such a fragment off
before a resumed run appends, so the redone record starts on a line of its own instead of
being glued to the fragment (which would make it unreadable and silently drop an episode).

Every other line must be a well-formed episode record: anything else (a line that is not
JSON, JSON of another shape, bytes that are not UTF-8) is a `RecordsError` naming the file
and line, never skipped, because a skipped record is a summary that is silently wrong.

Each record also carries `digest`, the SHA-256 (hex) of the previous record's digest
followed by the record's own canonical JSON (`json.dumps(record, sort_keys=True)` without
`digest`, the form the writer uses); the first record follows `CHAIN_SEED`. So a record
edited in place, a record removed from the middle or moved, and an edited digest all make
some line disagree with its digest, and reading refuses it. This guards against accidents
(a hand edit, a merge, a copy from another file), not against someone who means to forge:
anyone can recompute the chain. It cannot show records cut off the end of the file either;
a resumed run simply runs those episodes again. Files written before records carried
digests are chained once with `python -m harness.protocol.chain_records FILE`
(harness/protocol/chain_records.py).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from harness.util.atomic_files import atomic_write

# What `summarise` reads from a record and from each of its steps.
RECORD_KEYS = {"split": str, "episode": int, "status": str, "steps": list}
STEP_KEYS = {"method_acts": bool, "success": bool}
DIGEST = "digest"
CHAIN_SEED = "0" * 64  # the "previous digest" of a file's first record
CHAIN_COMMAND = "python -m harness.protocol.chain_records"
_TAIL_BLOCK = 1 << 16


class RecordsError(ValueError):
    """A records file holds something that is not an episode record (one-line message)."""


def record_digest(previous: str, record: dict[str, Any]) -> str:
    """The digest of `record` (its `digest` field left out) chained to `previous`."""
    body = {k: v for k, v in record.items() if k != DIGEST}
    canonical = json.dumps(body, sort_keys=True)
    return hashlib.sha256((previous + canonical).encode("utf-8")).hexdigest()


def append_json_line(path: Path, value: Any) -> None:
    """Append one JSON line, flushed and fsync'ed (no digest: for logs that never score)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    line = json.dumps(value, sort_keys=True) + "\n"
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(line)
        handle.flush()
        os.fsync(handle.fileno())


def append_record(path: Path, record: dict[str, Any]) -> None:
    """Append `record` with its digest, chained to the last record of `path`.

    The caller has read (and so verified) the file and cut any torn tail first, as
    harness.evaluation does on every resume; only the last line is read here.
    """
    chained = {**record, DIGEST: record_digest(_last_digest(path), record)}
    append_json_line(path, chained)


def _last_line(path: Path) -> bytes | None:
    """The last line of `path` without its newline (None for an empty or absent file)."""
    if not path.exists():
        return None
    with open(path, "rb") as handle:
        end = handle.seek(0, os.SEEK_END)
        if end == 0:
            return None
        tail = b""
        start = end
        while start > 0:
            start = max(0, start - _TAIL_BLOCK)
            handle.seek(start)
            tail = handle.read(end - start)
            if tail.rfind(b"\n", 0, len(tail) - 1) >= 0:
                break
    if not tail.endswith(b"\n"):
        raise RecordsError(f"{path} ends in a torn record; cut it (repair_torn_tail) before "
                           "appending")
    return tail[tail.rfind(b"\n", 0, len(tail) - 1) + 1:-1]


def _last_digest(path: Path) -> str:
    line = _last_line(path)
    if line is None:
        return CHAIN_SEED
    try:
        digest = json.loads(line).get(DIGEST)
    except (ValueError, AttributeError) as err:
        raise RecordsError(f"{path} ends in a line that is not a record") from err
    if not isinstance(digest, str):
        raise RecordsError(f"{path} ends in a record without a digest; add them with "
                           f"`{CHAIN_COMMAND} {path}`")
    return digest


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


def parse_records(path: Path) -> tuple[list[dict[str, Any]], bytes]:
    """The records of `path` as they stand, digests unchecked, and its torn tail (b"" when
    none). RecordsError for a line that is not a record, naming the file and the line."""
    if not path.exists():
        return [], b""
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise RecordsError(f"{path} is not UTF-8 text (line {line}, byte {err.start}); it is "
                           "not a records file of this harness") from err
    lines = text.split("\n")
    torn = lines.pop()  # "" when the file ends with a newline; otherwise the torn last line
    records = []
    for number, line in enumerate(lines, start=1):
        where = f"{path} line {number}"
        try:
            value = json.loads(line)
        except json.JSONDecodeError as err:
            raise RecordsError(f"{where} is not JSON ({err.msg}); delete the file or choose "
                               "another --out") from err
        records.append(_check_record(value, where))
    return records, torn.encode("utf-8")


def verify_chain(path: Path, records: list[dict[str, Any]]) -> None:
    """RecordsError naming the first line of `path` whose digest is missing or wrong."""
    previous = CHAIN_SEED
    for number, record in enumerate(records, start=1):
        where = f"{path} line {number}"
        digest = record.get(DIGEST)
        if digest is None and number == 1:
            raise RecordsError(f"{where} has no digest (written before records carried "
                               f"them); add them with `{CHAIN_COMMAND} {path}`, or delete "
                               "the run")
        if digest != record_digest(previous, record):
            raise RecordsError(f"{where} does not match its digest (a record edited, removed "
                               "or reordered after it was written?); restore the file or "
                               "delete the run")
        previous = digest


def read_records(path: Path) -> list[dict[str, Any]]:
    """Every record of `path`, its digest chain verified; a torn last line (killed
    mid-write) is left out.

    RecordsError for anything else that is not a record or breaks the chain, naming the
    file and the line.
    """
    records, _ = parse_records(path)
    verify_chain(path, records)
    return records


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON through a temporary file and a rename, so readers never see half a file."""
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    with atomic_write(path) as handle:
        handle.write(text.encode("utf-8"))
