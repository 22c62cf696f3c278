"""`--executor ray` with no `--ray-address` does what `ray.init()` does: it joins the
cluster `ray start` runs on this machine (or RAY_ADDRESS) and otherwise starts a Ray of
this machine for the run (docs/ray.md).

A fresh driver process with nothing started first, as on a workstation: RAY_TMPDIR points
Ray at a directory of its own, so no cluster of another user of this machine is found
(Ray looks for `ray start`'s address file there), and RAY_ADDRESS is unset.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

pytest.importorskip("ray")
# one Ray at a time (`pytest --dist loadgroup`); a Ray start and a real episode
pytestmark = [pytest.mark.xdist_group("ray"), pytest.mark.slow]

MARK = "FOLD_HARNESS_TEST_RAY_DEFAULT"


def _eval(out: Path, cache: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "harness.cli", "eval", "--method", "random", "--task",
            "triangle", "--split", "si", "--episodes", "1", "--preset", "tiny", "--out",
            str(out), "--cache", str(cache), "--no-progress", *extra]


def _marked(marker: str) -> list[int]:
    """Pids of processes started with our marker in their environment (Ray's included)."""
    needle = f"{MARK}={marker}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if needle in (entry / "environ").read_bytes().split(b"\0"):
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


def test_no_address_and_no_cluster_starts_a_ray_for_the_run(tmp_path, shared_cache):
    temp = tempfile.mkdtemp(prefix="fh-rayd-", dir="/tmp")  # short: Ray's socket paths
    token = Path(temp) / "auth_token"
    token.write_text(secrets.token_hex(32))
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env.update({"RAY_TMPDIR": temp, "RAY_AUTH_TOKEN_PATH": str(token),
                "RAY_USAGE_STATS_ENABLED": "0", MARK: temp})
    try:
        local = subprocess.run(_eval(tmp_path / "local", shared_cache), capture_output=True,
                               text=True, env=env, timeout=600)
        assert local.returncode == 0, local.stderr
        done = subprocess.run(_eval(tmp_path / "ray", shared_cache, "--executor", "ray"),
                              capture_output=True, text=True, env=env, timeout=900)
        assert done.returncode == 0, done.stderr
        assert "ray: 1 episodes ran on 1 node" in done.stderr
        assert ((tmp_path / "ray" / "summary.json").read_bytes()
                == (tmp_path / "local" / "summary.json").read_bytes())
    finally:
        for pid in _marked(temp):  # anything Ray left behind, ours only
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        shutil.rmtree(temp, ignore_errors=True)
