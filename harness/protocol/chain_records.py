"""Add the digest chain (harness/protocol/records.py) to records.jsonl files written without it.

    python -m harness.protocol.chain_records runs/x/records.jsonl [more records.jsonl ...]

Each record is rewritten in the writer's own form (`json.dumps(..., sort_keys=True)`) with
its `digest` added and nothing else changed, so its run's summary.json stays the one its
records give. A torn last line (a killed run) is kept as it is: the next resume cuts it.
A file that is already chained is left alone; one that is partly chained is refused,
because chaining it would bless whatever broke its chain. The chain vouches only for
records as they stand when it is added: check a file you did not write before chaining it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from harness.protocol.records import (
    CHAIN_SEED,
    DIGEST,
    RecordsError,
    parse_records,
    record_digest,
    verify_chain,
)
from harness.util.atomic_files import atomic_write


def chain_file(path: Path) -> int:
    """Add the chain to `path` in place; the number of records chained (0: already was).

    RecordsError (one line) for a file that is not records or is partly chained."""
    if not path.is_file():
        raise RecordsError(f"{path}: no such file")
    records, torn = parse_records(path)
    chained = [r for r in records if DIGEST in r]
    if len(chained) == len(records):  # already chained (or empty): only check it holds
        verify_chain(path, records)
        return 0
    if chained:
        raise RecordsError(f"{path} is partly chained ({len(chained)} of {len(records)} "
                           "records carry a digest); restore it or delete the run")
    previous = CHAIN_SEED
    lines = []
    for record in records:
        previous = record_digest(previous, record)
        lines.append(json.dumps({**record, DIGEST: previous}, sort_keys=True) + "\n")
    mode = path.stat().st_mode & 0o7777
    with atomic_write(path) as handle:  # a crash leaves the old file whole, never half
        os.fchmod(handle.fileno(), mode)
        handle.write("".join(lines).encode("utf-8") + torn)
    return len(records)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m harness.protocol.chain_records",
        description="Add the digest chain to records.jsonl files written without it.")
    parser.add_argument("files", nargs="+", type=Path, metavar="RECORDS_JSONL")
    args = parser.parse_args(argv)
    try:
        for path in args.files:
            count = chain_file(path)
            print(f"{path}: " + (f"{count} records chained" if count else "already chained"),
                  file=sys.stderr)
    except RecordsError as err:
        print(f"chain_records: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
