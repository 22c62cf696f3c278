"""Append-only records survive a torn last line; atomic JSON never leaves half a file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.metrics import mean_vertex_distance, summarise_split
from harness.records import append_record, read_records, write_json_atomic


def test_torn_last_line_is_skipped(tmp_path):
    path = tmp_path / "records.jsonl"
    append_record(path, {"episode": 0})
    append_record(path, {"episode": 1})
    with open(path, "a") as handle:
        handle.write('{"episode": 2, "ste')  # killed mid-write
    assert [r["episode"] for r in read_records(path)] == [0, 1]


def test_atomic_json_replaces_whole_file(tmp_path):
    path = tmp_path / "summary.json"
    write_json_atomic(path, {"a": 1})
    write_json_atomic(path, {"b": 2})
    assert json.loads(path.read_text()) == {"b": 2}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_mean_vertex_distance_and_shape_check():
    a = np.zeros((4, 3))
    b = np.zeros((4, 3))
    b[:, 0] = 0.01
    assert mean_vertex_distance(a, b) == pytest.approx(0.01)
    with pytest.raises(ValueError, match="shape"):
        mean_vertex_distance(a, np.zeros((5, 3)))


def test_summary_counts_lost_steps_as_failures():
    records = [
        {"status": "ok", "steps": [
            {"method_acts": True, "error_m": 0.001, "success": True},
            {"method_acts": False, "error_m": 0.5, "success": False}]},
        {"status": "diverged", "steps": [
            {"method_acts": True, "error_m": None, "success": False}]},
    ]
    stats = summarise_split(records)
    assert (stats["steps"], stats["method_steps"]) == (3, 2)
    assert stats["success_rate"] == pytest.approx(1 / 3)
    assert stats["method_step_success_rate"] == 0.5
    assert stats["episode_success_rate"] == 0.5
    assert stats["mean_error_m"] == pytest.approx(0.2505)
    assert stats["method_step_mean_error_m"] == pytest.approx(0.001)
    assert stats["diverged_episodes"] == 1
