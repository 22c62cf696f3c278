"""Canonical JSON and the one digest of parameters: one spelling per value.

A bottom-layer module (numpy and the standard library only), so that every cache key in
the package (settled initial states in `harness.sim`, datasets in `harness.data`, oracle
references and run identities in the protocol) is hashed the same way.

Datasets are cached by a hash of their parameters and must be byte-identical when written
twice, so every dict that reaches the disk goes through `jsonable` first: keys sorted,
tuples as lists, numpy scalars as Python numbers, and anything JSON cannot represent
exactly (NaN, objects) refused with the path of the offending value.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np


def jsonable(value: Any, where: str = "value") -> Any:
    """`value` as plain, key-sorted JSON data; ValueError naming the first bad entry."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{where} is {value}, which JSON cannot store")
        return float(value)
    if isinstance(value, Mapping):
        out = {}
        for key in sorted(value, key=str):
            if not isinstance(key, str):
                raise ValueError(f"{where} has a non-string key {key!r}")
            out[key] = jsonable(value[key], f"{where}.{key}")
        return out
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v, f"{where}[{i}]") for i, v in enumerate(value)]
    raise ValueError(f"{where} is a {type(value).__name__}, which JSON cannot store")


def canonical_json(value: Any) -> str:
    """The one JSON text of `value` (sorted keys, no spaces, ASCII)."""
    return json.dumps(jsonable(value), sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True, allow_nan=False)


def parameters_digest(parameters: Mapping[str, Any]) -> str:
    """Full SHA-256 hex digest of the canonical JSON of `parameters`."""
    return hashlib.sha256(canonical_json(dict(parameters)).encode("ascii")).hexdigest()


def differing_keys(stored: Any, expected: Any, prefix: str = "") -> list[str]:
    """Dotted paths where two JSON values differ (a missing key counts as differing)."""
    if isinstance(stored, dict) and isinstance(expected, dict):
        out: list[str] = []
        for key in sorted(set(stored) | set(expected)):
            path = f"{prefix}.{key}" if prefix else key
            if key not in stored or key not in expected:
                out.append(path)
            else:
                out.extend(differing_keys(stored[key], expected[key], path))
        return out
    return [] if stored == expected and type(stored) is type(expected) else [prefix or "<root>"]
