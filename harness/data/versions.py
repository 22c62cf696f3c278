"""Software versions worth recording next to generated data (they change its bytes)."""

from __future__ import annotations

import platform
from importlib import metadata

_PACKAGES = ("fold-harness", "numpy", "pybullet", "triangle", "zarr", "numcodecs")


def software_versions() -> dict[str, str]:
    """{package: version} of the packages that shape a dataset, plus Python's."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
