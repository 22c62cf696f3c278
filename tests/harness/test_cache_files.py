"""A damaged cache entry is recomputed with a one-line warning."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from harness.evaluation import EvalConfig, evaluate


def _config(out, cache) -> EvalConfig:
    return EvalConfig(method="oracle", task="corner", out=out, splits=("ut",), episodes=1,
                      sim_preset="tiny", cache_dir=cache, progress=False, workers=1)


@pytest.fixture(scope="module")
def base_cache(tmp_path_factory):
    """A cache holding one episode's settled state and oracle reference, and its summary."""
    root = tmp_path_factory.mktemp("cache-base")
    evaluate(_config(root / "run", root / "cache"))
    return root / "cache", (root / "run" / "summary.json").read_bytes()


def _damage(path, how: str) -> None:
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "zero_length":
        path.write_bytes(b"")
    elif how == "bad_crc":
        with zipfile.ZipFile(path) as archive:
            info = archive.infolist()[0]
        start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
        at = start + info.compress_size // 2
        path.write_bytes(data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1:])
    elif how == "missing_member":
        np.savez(path, something_else=np.zeros(3))
    else:
        raise AssertionError(how)


@pytest.mark.parametrize("how", ["truncated", "bad_crc", "missing_member", "zero_length"])
def test_corrupt_state_and_reference_are_recomputed(tmp_path, base_cache, how):
    cache, summary = base_cache
    cache = shutil.copytree(cache, tmp_path / "cache")
    (state,) = (cache / "states").glob("*.npz")
    (reference,) = (cache / "references").rglob("*.npz")
    for path in (state, reference):
        _damage(path, how)

    # a fresh process: the settled state is read in episode processes, whose stderr is its
    run = subprocess.run(
        [sys.executable, "-m", "harness.cli", "eval", "--method", "oracle", "--task", "corner",
         "--split", "ut", "--episodes", "1", "--preset", "tiny", "--out", str(tmp_path / "run"),
         "--cache", str(cache), "--no-progress", "--workers", "1"], capture_output=True,
        text=True)
    assert run.returncode == 0, run.stderr
    warnings = [line for line in run.stderr.splitlines() if "corrupt" in line]
    assert {w.split()[4] for w in warnings} == {str(state), str(reference)}, warnings
    assert all(w.startswith("warning: corrupt cache entry ") and w.endswith("recomputing it")
               for w in warnings)
    assert (tmp_path / "run" / "summary.json").read_bytes() == summary  # the same numbers
    for path in (state, reference):  # healed: the recomputed entry replaced the bad one
        with np.load(path) as data:
            assert len(data.files) >= 1 and "something_else" not in data.files
