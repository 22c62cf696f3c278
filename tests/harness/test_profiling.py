"""With FOLD_HARNESS_PROFILE_DIR set, the harness's child processes leave whole cProfile
stats behind, episode servers included (which their parent stops as soon as their
result is in); unset, none."""

from __future__ import annotations

import os
import pstats
import subprocess
import sys
from pathlib import Path

from harness.util.profiling import PROFILE_ENV

ROOT = Path(__file__).resolve().parents[2]


def _eval(tmp_path: Path, profiles: Path | None) -> None:
    env = {k: v for k, v in os.environ.items() if k != PROFILE_ENV}
    if profiles is not None:
        env[PROFILE_ENV] = str(profiles)
    subprocess.run([sys.executable, "-m", "harness.cli", "eval", "--method", "noop",
                    "--task", "corner", "--preset", "tiny", "--episodes", "1", "--split",
                    "si", "--workers", "1", "--out", str(tmp_path / "out"), "--cache",
                    str(tmp_path / "cache"), "--no-progress"],
                   check=True, cwd=ROOT, env=env, capture_output=True)


def test_children_write_their_profiles(tmp_path):
    profiles = tmp_path / "profiles"
    _eval(tmp_path, profiles)
    names = sorted(p.name.split("-")[0] for p in profiles.glob("*.prof"))
    assert names == ["rollout", "server", "settle_job"], names
    for path in profiles.glob("*.prof"):
        stats = pstats.Stats(str(path))
        assert any(name == "stepSimulation" or "stepSimulation" in name
                   for _, _, name in stats.stats), path.name  # type: ignore[attr-defined]
    assert all(p.name.endswith(".prof") for p in profiles.iterdir())  # no partial file


def test_no_profiles_without_the_variable(tmp_path):
    _eval(tmp_path, None)
    assert not list(tmp_path.rglob("*.prof"))
