"""The few zarr calls the dataset store makes, for zarr 3 (format v3) and zarr 2.16+ (v2).

Kept in one place so the writer and reader never branch on the library version. Arrays are
compressed with Zstandard at a fixed level: lossless, deterministic for the same input and
library version (so datasets are byte-identical across writes), and much faster to read
than the default gzip of older zarr.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import zarr

ZARR_MAJOR = int(zarr.__version__.split(".")[0])
ZSTD_LEVEL = 3

# Exceptions a damaged store can raise from zarr or its codecs (bad JSON, missing nodes,
# truncated or garbled chunks); the reader turns them into one-line DatasetErrors.
STORE_ERRORS: tuple[type[BaseException], ...] = (OSError, ValueError, KeyError, TypeError,
                                                 RuntimeError, IndexError, AttributeError)


def create_root(path: Path) -> Any:
    """A new, empty root group in the (existing, empty) directory `path`."""
    if ZARR_MAJOR >= 3:
        return zarr.open_group(str(path), mode="w", zarr_format=3)
    return zarr.open_group(str(path), mode="w")


def open_root(path: Path) -> Any:
    """The root group of an existing store, read-only."""
    return zarr.open_group(str(path), mode="r")


def write_array(group: Any, name: str, data: np.ndarray, chunks: tuple[int, ...]) -> None:
    if ZARR_MAJOR >= 3:
        from zarr.codecs import ZstdCodec

        group.create_array(name, data=data, chunks=chunks,
                           compressors=ZstdCodec(level=ZSTD_LEVEL))
    else:
        import numcodecs

        group.create_dataset(name, data=data, chunks=chunks,
                             compressor=numcodecs.Zstd(level=ZSTD_LEVEL))


def member_names(group: Any) -> list[str]:
    """Names of a group's sub-groups and arrays."""
    return sorted(group.keys())
