"""How long an evaluation took: per episode wall time and the method's act() latency.

Kept apart from records.jsonl and summary.json on purpose: those hold the protocol's
numbers, which the same seed must reproduce byte for byte; seconds never repeat. Each
finished episode appends one line to `timings.jsonl` (as records do, so a resumed run adds
to it), and `timings.json` summarises every line after each invocation.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path
from typing import Any

from harness.protocol.records import append_json_line, repair_torn_tail, write_json_atomic

TIMINGS_LOG = "timings.jsonl"
TIMINGS = "timings.json"


def append_timing(out: Path, split: str, episode: int, run: str, episode_seconds: float,
                  act_seconds: list[float]) -> None:
    """One episode's seconds; act_seconds is empty where the method acts inside the episode
    server (the privileged oracle), so nothing measured it."""
    append_json_line(out / TIMINGS_LOG, {
        "split": split, "episode": episode, "run": run,
        "episode_seconds": round(episode_seconds, 3),
        "act_seconds": [round(s, 4) for s in act_seconds]})


def _read(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    repair_torn_tail(path)
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # timings inform, they never score: a bad line is not worth a stop
    return rows


def summarise_timings(out: Path, invocation: dict[str, float]) -> dict[str, Any]:
    """Write and return `timings.json`: totals over every timed episode, and the last
    invocation's own wall-clock split (references, episodes)."""
    rows = _read(out / TIMINGS_LOG)
    acts = [s for r in rows for s in r.get("act_seconds", [])]
    episodes = [float(r["episode_seconds"]) for r in rows if "episode_seconds" in r]
    summary = {
        "episodes_timed": len(rows),
        "episode_seconds_total": round(sum(episodes), 1),
        "episode_seconds_mean": round(statistics.fmean(episodes), 2) if episodes else None,
        "act_calls": len(acts),
        "act_seconds_mean": round(statistics.fmean(acts), 4) if acts else None,
        "act_seconds_p95": (round(statistics.quantiles(acts, n=20)[-1], 4)
                            if len(acts) >= 2 else (acts[0] if acts else None)),
        "act_seconds_max": max(acts) if acts else None,
        "last_invocation": {k: round(v, 1) for k, v in invocation.items()},
    }
    write_json_atomic(out / TIMINGS, summary)
    return summary


TRAINING_TIMING = "training_timing.json"


def record_training_sitting(out: Path, seconds: float, device: str) -> dict[str, Any]:
    """Add one `harness train` invocation's wall seconds to `out/training_timing.json`.

    A training is often made in several sittings: killed and resumed, or finished and then
    reused by a later `harness run`, which loads the finished checkpoint in seconds. Each
    sitting is kept and `train_seconds` is their sum, so a reuse never overwrites the hour
    the training took (it did before: results/README.md, "Deng et al.").
    """
    path = out / TRAINING_TIMING
    sittings: list[dict[str, Any]] = []
    try:
        earlier = json.loads(path.read_text(encoding="utf-8"))
        sittings = list(earlier.get("sittings") or [
            {"seconds": earlier["train_seconds"], "device": earlier.get("device")}])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass  # none yet, or unreadable: start the list with this sitting
    sittings.append({"seconds": round(seconds, 1), "device": device})
    timing = {"train_seconds": round(sum(float(s["seconds"]) for s in sittings), 1),
              "device": device, "sittings": sittings}
    write_json_atomic(path, timing)
    return timing
