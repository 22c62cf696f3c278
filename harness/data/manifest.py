"""A checksum per file of a dataset, so a missing or damaged chunk is never read as data.

zarr reads a missing chunk file as the array's fill value: a deleted RGB chunk becomes a
black frame, silently. And zarr 3 does not write chunks that hold only the fill value, so
"missing" can be legal. The writer therefore records every file it wrote (path relative to
the store, SHA-256 of its bytes) in the root attributes; a file listed there must exist
with those bytes, and a chunk not listed is one that was never written.

The root metadata files hold the manifest itself and are checked by the reader's format,
version and parameter checks instead.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

ROOT_METADATA = frozenset({"zarr.json", ".zgroup", ".zattrs", ".zmetadata"})
WRITER_LOCK = ".writer.lock"  # held by a live writer inside its partial directory


def file_digest(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _listed(root: Path) -> list[str]:
    names = []
    for path in root.rglob("*"):
        rel = path.relative_to(root).as_posix()
        if path.is_file() and rel not in ROOT_METADATA and rel != WRITER_LOCK:
            names.append(rel)
    return sorted(names)


def build_manifest(root: Path) -> dict[str, str]:
    """{relative path: sha256} of every data file of the store at `root`."""
    return {rel: file_digest(root / rel) for rel in _listed(root)}


def manifest_problem(root: Path, manifest: dict[str, str], prefix: str = "") -> str | None:
    """What is wrong with the files under `prefix` (all of them when empty), or None.

    With an empty prefix, files the manifest does not list are a problem too.
    """
    for rel, digest in manifest.items():
        if not rel.startswith(prefix):
            continue
        path = root / rel
        if not path.is_file():
            return f"{rel} is missing (the manifest lists it)"
        if file_digest(path) != digest:
            return f"{rel} does not match its checksum"
    if not prefix:
        extra = sorted(set(_listed(root)) - set(manifest))
        if extra:
            return f"{extra[0]} is not in the manifest ({len(extra)} such files)"
    return None
