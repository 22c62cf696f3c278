"""Append-only records survive a torn last line, refuse anything that is not a record and
show tampering through their digest chain; atomic JSON never leaves half a file."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main
from harness.evaluation import EvalConfig, evaluate
from harness.protocol import chain_records
from harness.protocol.metrics import mean_vertex_distance, summarise_split
from harness.protocol.records import (
    RecordsError,
    append_record,
    read_records,
    repair_torn_tail,
    write_json_atomic,
)

REPO = Path(__file__).resolve().parents[2]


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
    records = read_records(path)  # and its digest chains to the last whole record
    assert [r["episode"] for r in records] == [0, 1, 2]
    assert records[2]["digest"] == _sha256(records[1]["digest"], _record(2))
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
    """A resumed run cuts a torn last line off, so the redone record starts on a line of
    its own and the records come out byte-identical to an uninterrupted run's."""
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

    evaluate(config)  # an untouched finished run: its chain verifies, nothing changes
    assert (records.read_bytes(), summary.read_bytes()) == (whole_records, whole_summary)

    edited = json.loads(lines[1])
    edited["steps"][0]["success"] = not edited["steps"][0]["success"]
    records.write_bytes(lines[0] + json.dumps(edited, sort_keys=True).encode() + b"\n"
                        + lines[2])
    with pytest.raises(RecordsError, match=f"^{records} line 2 does not match its digest"):
        evaluate(config)
    assert summary.read_bytes() == whole_summary  # not re-summarised from the edit


def _sha256(previous: str, record: dict) -> str:
    """The digest as harness/protocol/records.py documents it, written out again here."""
    body = json.dumps({k: v for k, v in record.items() if k != "digest"}, sort_keys=True)
    return hashlib.sha256((previous + body).encode()).hexdigest()


def _three(tmp_path) -> tuple[Path, list[bytes]]:
    path = tmp_path / "records.jsonl"
    for episode in range(3):
        append_record(path, _record(episode))
    return path, path.read_bytes().splitlines(keepends=True)


def test_each_digest_chains_the_record_to_the_one_before(tmp_path):
    _, lines = _three(tmp_path)
    digests = [json.loads(line)["digest"] for line in lines]
    assert digests[0] == _sha256("0" * 64, _record(0))
    assert digests[1] == _sha256(digests[0], _record(1))
    assert digests[2] == _sha256(digests[1], _record(2))
    assert lines[0] == (json.dumps({**_record(0), "digest": digests[0]}, sort_keys=True)
                        + "\n").encode()  # the writer's canonical form, digest added


def _edit(line: bytes, **changes) -> bytes:
    return json.dumps({**json.loads(line), **changes}, sort_keys=True).encode() + b"\n"


@pytest.mark.parametrize(("damage", "line"), [
    ("edited", 2),  # a rate changed by hand, the digest left as it was
    ("digest_edited", 2),
    ("deleted", 2),  # line 3 now follows line 1
    ("reordered", 2),
    ("episode_edited", 3),
    ("added_without_digest", 4),
])
def test_tampering_breaks_the_chain_at_the_line(tmp_path, damage, line):
    path, lines = _three(tmp_path)
    steps = [{"method_acts": True, "success": False, "error_m": 0.02}]
    damaged = {
        "edited": [lines[0], _edit(lines[1], steps=steps), lines[2]],
        "digest_edited": [lines[0], _edit(lines[1], digest="f" * 64), lines[2]],
        "deleted": [lines[0], lines[2]],
        "reordered": [lines[0], lines[2], lines[1]],
        "episode_edited": [lines[0], lines[1], lines[2].replace(b'"episode": 2', b'"episode": 7')],
        "added_without_digest": [*lines, json.dumps(_record(3)).encode() + b"\n"],
    }[damage]
    path.write_bytes(b"".join(damaged))
    with pytest.raises(RecordsError) as err:
        read_records(path)
    assert str(err.value) == (f"{path} line {line} does not match its digest (a record "
                              "edited, removed or reordered after it was written?); restore "
                              "the file or delete the run")


def test_whitespace_alone_does_not_break_the_chain(tmp_path):
    """The digest covers a record's content, not its bytes: a reformatted line still holds."""
    path, lines = _three(tmp_path)
    path.write_bytes(lines[0] + lines[1].replace(b", ", b",  ") + lines[2])
    assert [r["episode"] for r in read_records(path)] == [0, 1, 2]


def _copy_run(tmp_path: Path, name: str = "random-corner-default") -> Path:
    run = tmp_path / name
    shutil.copytree(REPO / "results" / "runs" / name, run)
    return run


def test_unchained_records_are_refused_naming_the_migration(tmp_path, capsys):
    """A run written before records carried digests: refused, then chained by the command
    it names into exactly the committed (migrated) file."""
    run = _copy_run(tmp_path)
    path = run / "records.jsonl"
    chained = path.read_bytes()
    path.write_bytes(b"".join(_edit_out_digest(line) for line in chained.splitlines(True)))
    message = (f"{path} line 1 has no digest (written before records carried them); add "
               f"them with `python -m harness.protocol.chain_records {path}`, or delete the run")
    with pytest.raises(RecordsError) as err:
        read_records(path)
    assert str(err.value) == message
    assert main(["table", str(run)]) == 2
    assert capsys.readouterr().err == f"harness: error: {message}\n"

    assert chain_records.main([str(path)]) == 0
    assert capsys.readouterr().err == f"{path}: 30 records chained\n"
    assert path.read_bytes() == chained  # only the digests were added, as committed
    assert chain_records.main([str(path)]) == 0  # already chained: left alone
    assert capsys.readouterr().err == f"{path}: already chained\n"
    assert path.read_bytes() == chained


def _edit_out_digest(line: bytes) -> bytes:
    record = json.loads(line)
    del record["digest"]
    return json.dumps(record, sort_keys=True).encode() + b"\n"


def test_a_partly_chained_file_is_not_chained(tmp_path, capsys):
    path, lines = _three(tmp_path)
    path.write_bytes(lines[0] + _edit_out_digest(lines[1]) + lines[2])
    before = path.read_bytes()
    assert chain_records.main([str(path)]) == 2
    assert capsys.readouterr().err == (f"chain_records: error: {path} is partly chained (2 of "
                                       "3 records carry a digest); restore it or delete the "
                                       "run\n")
    assert path.read_bytes() == before


def test_chaining_keeps_a_torn_tail_for_the_resume_to_cut(tmp_path):
    path = tmp_path / "records.jsonl"
    path.write_bytes(json.dumps(_record(0)).encode() + b"\n" + b'{"episode": 1, "ste')
    assert chain_records.chain_file(path) == 1
    assert path.read_bytes().endswith(b'\n{"episode": 1, "ste')
    assert repair_torn_tail(path)
    append_record(path, _record(1))
    assert [r["episode"] for r in read_records(path)] == [0, 1]


@pytest.mark.parametrize("command", ["table", "chart"])
def test_table_and_chart_refuse_an_edited_run(tmp_path, capsys, command):
    """A record made a success by hand (the split's rate would rise) is refused."""
    run = _copy_run(tmp_path)
    path = run / "records.jsonl"
    lines = path.read_bytes().splitlines(keepends=True)
    record = json.loads(lines[2])
    assert record["steps"][0]["success"] is False
    record["steps"][0]["success"] = True
    lines[2] = json.dumps(record, sort_keys=True).encode() + b"\n"
    path.write_bytes(b"".join(lines))
    argv = [command, str(run)] + (["--out", str(tmp_path / "c.png")] if command == "chart"
                                  else [])
    assert main(argv) == 2
    assert capsys.readouterr().err == (
        f"harness: error: {path} line 3 does not match its digest (a record edited, removed "
        "or reordered after it was written?); restore the file or delete the run\n")
    assert not (tmp_path / "c.png").exists()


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
