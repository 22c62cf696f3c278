"""The one error type of the dataset store, so callers can tell bad data from a bug."""

from __future__ import annotations


class DatasetError(RuntimeError):
    """A dataset directory is missing, corrupt, of another format or version, or was
    generated with other parameters than expected. The message is one line and names the
    path and what is wrong."""
