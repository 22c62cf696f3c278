"""Append-only records survive a torn last line and refuse anything that is not a record;
atomic JSON never leaves half a file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.evaluation import EvalConfig, evaluate
from harness.metrics import mean_vertex_distance, summarise_split
from harness.records import (
    RecordsError,
    append_record,
    read_records,
    repair_torn_tail,
    write_json_atomic,
)


def _record(episode: int) -> dict:
    return {"split": "si", "episode": episode, "status": "ok",
            "steps": [{"method_acts": True, "success": True, "error_m": 0.0}]}


def test_torn_last_line_is_skipped_then_cut(tmp_path):
    path = tmp_path / "records.jsonl"
    append_record(path, _record(0))
    append_record(path, _record(1))
    with open(path, "a") as handle:
        handle.write('{"episode": 2, "ste')  # killed mid-write
    assert [r["episode"] for r in read_records(path)] == [0, 1]
    assert repair_torn_tail(path)
    append_record(path, _record(2))  # the redone record starts on its own line
    assert [r["episode"] for r in read_records(path)] == [0, 1, 2]
    assert not repair_torn_tail(path)


@pytest.mark.parametrize(("line", "message"), [
    (b"[1, 2, 3]\n", "line 2 is a JSON list, not an episode record"),
    (b'{"split": "si", "episode": 1, "status": "ok"}\n',
     "line 2 is not an episode record: 'steps' is missing or not a list"),
    (b'{"split": "si", "episode": 1, "status": "ok", "steps": [7]}\n',
     "line 2 is not an episode record: step 0 lacks method_acts / success"),
    (b'{"split": "si", "ep\n', "line 2 is not JSON"),
    (b'{"split": "\xff\xfe"}\n', "is not UTF-8 text (line 2"),
])
def test_anything_but_a_record_is_refused_naming_file_and_line(tmp_path, line, message):
    path = tmp_path / "records.jsonl"
    append_record(path, _record(0))
    with open(path, "ab") as handle:
        handle.write(line)
    with pytest.raises(RecordsError) as err:
        read_records(path)
    assert str(err.value).startswith(str(path)) and message in str(err.value)
    assert "\n" not in str(err.value)


def test_resume_from_a_torn_tail_is_byte_identical(tmp_path, shared_cache):
    """Issue #7 case 1: the redone record used to be glued to the fragment and lost."""
    config = EvalConfig(method="oracle", task="triangle", out=tmp_path / "torn",
                        splits=("si",), episodes=3, sim_preset="tiny", cache_dir=shared_cache,
                        progress=False)
    evaluate(config)
    records = config.out / "records.jsonl"
    summary = config.out / "summary.json"
    whole_records, whole_summary = records.read_bytes(), summary.read_bytes()
    lines = whole_records.splitlines(keepends=True)
    assert len(lines) == 3
    records.write_bytes(b"".join(lines[:2]) + lines[2][: len(lines[2]) // 2])  # killed
    summary.unlink()

    evaluate(config)
    assert records.read_bytes() == whole_records  # cut, redone, appended on its own line
    assert summary.read_bytes() == whole_summary
    assert json.loads(whole_summary)["splits"]["si"]["steps"] == 6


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
