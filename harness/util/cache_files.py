"""Reading cache entries that may be damaged: the cache is derived data, so it heals.

A cached initial state or oracle reference can be truncated by a full disk, garbled by a
bad copy, or emptied by hand. Failing the run over it would be wrong (the entry can be
recomputed, bit for bit), and so would trusting it. `read_npz_entry` returns None for a
damaged entry after one warning line naming the file; the caller recomputes it and the
atomic write replaces the bad file.
"""

from __future__ import annotations

import sys
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np

T = TypeVar("T")

# what numpy and zipfile raise for a damaged npz: truncated, bad CRC, missing member, empty
CORRUPT_ENTRY_ERRORS: tuple[type[BaseException], ...] = (
    zipfile.BadZipFile, EOFError, KeyError, ValueError, OSError, zlib.error)


class BadEntry(ValueError):
    """Raised by a reader whose npz loaded but holds the wrong arrays."""


def read_npz_entry(path: Path, read: Callable[[np.lib.npyio.NpzFile], T]) -> T | None:
    """`read(npz)` of the entry at `path`; None when it is missing or damaged (warned)."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            return read(data)
    except CORRUPT_ENTRY_ERRORS as err:
        detail = " ".join(str(err).split()) or type(err).__name__
        print(f"warning: corrupt cache entry {path} ({type(err).__name__}: {detail}); "
              "recomputing it", file=sys.stderr)
        return None
