"""benchmarks/table1_cost.py reads what a Table I run left (timings.tsv, the tuning
records, each run's timings.json) into per-method minutes and the whole table's CPU-hours."""

from __future__ import annotations

import json
from pathlib import Path

from tests.harness.conftest import script_module


def _module():
    return script_module("benchmarks/table1_cost.py")


def test_minutes_come_from_the_runs_files(tmp_path: Path) -> None:
    table1, tuning = tmp_path / "table1", tmp_path / "tuning"
    for name, episodes, seconds in (("deng-corner-si", 150, 3000.0), ("deng-half-si", 150, 1500.0),
                                    ("noop-corner-si", 150, 900.0)):
        (table1 / name).mkdir(parents=True)
        (table1 / name / "timings.json").write_text(json.dumps(
            {"episodes_timed": episodes, "episode_seconds_total": seconds}))
    (table1 / "timings.tsv").write_text("demos all 100\t3600\ntune deng\t2400\n"
                                        "eval deng corner si\t1200\neval deng corner si\t600\n"
                                        "eval deng half si\t1200\neval noop corner si\t600\n")
    tuning.mkdir()
    (tuning / "deng.json").write_text(json.dumps({"chosen": "recipe", "trials": [
        {"name": "recipe", "train_minutes": 40.0}, {"name": "wide", "train_minutes": 50.0}]}))
    text = _module().report(table1, tuning, cores=2, project=16)
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
            for line in text.splitlines() if line.startswith("| ") and "---" not in line}
    # the interrupted deng corner evaluation adds its two sittings: 30 + 20 min
    assert rows["deng"] == ["40.0", "90.0", "50.0", "300", "15.0", "6.2"]
    assert rows["noop"] == ["--", "--", "10.0", "150", "6.0", "1.2"]
    # wall: 60 demos + 90 tuning + 50 + 10 evaluation = 210 min = 3.5 h, 7.0 CPU-hours
    assert "Whole table: 3.5 h wall on 2 cores = 7.0 CPU-hours" in text
