"""harness/util/atomic_files.py: whole files, and the umask's mode for every one of them."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import pytest

from harness.util.atomic_files import atomic_write, new_file_mode, temporary_directory


@contextlib.contextmanager
def _umask(mask: int) -> Iterator[None]:
    before = os.umask(mask)
    try:
        yield
    finally:
        os.umask(before)


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002, 0o077])
def test_files_and_directories_get_the_umask_mode(mask, tmp_path):
    """tempfile made them 0600 and 0700, whatever the umask."""
    with _umask(mask):
        with atomic_write(tmp_path / "a.json") as handle:
            handle.write(b"{}")
        made = temporary_directory(tmp_path, ".partial-")
        probed = new_file_mode(tmp_path)
    assert oct((tmp_path / "a.json").stat().st_mode & 0o777) == oct(0o666 & ~mask)
    assert oct(made.stat().st_mode & 0o777) == oct(0o777 & ~mask)
    assert oct(probed) == oct(0o666 & ~mask)
    # nothing is left beside them: no temporary file, no probe
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["a.json", made.name])


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "kept.txt"
    path.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_write(path) as handle:
        handle.write(b"new, half")
        raise RuntimeError("killed midway")
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["kept.txt"]
