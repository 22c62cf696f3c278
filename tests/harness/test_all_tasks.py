"""`--task all`: one dataset of every task, one model, every task evaluated (tiny preset)."""

from __future__ import annotations

import json

import pytest

from harness.cli import main
from harness.data import DemoDataset
from tasks import list_tasks


@pytest.mark.slow
def test_run_all_builds_every_tasks_demos_and_prints_one_row_per_task(tmp_path, shared_cache,
                                                                      capsys):
    out = tmp_path / "all"
    code = main(["run", "--method", "oracle", "--task", "all", "--preset", "tiny",
                 "--episodes", "1", "--demos", "1", "--split", "si", "--out", str(out),
                 "--cache", str(shared_cache), "--no-progress", "--workers", "2"])
    assert code == 0
    printed = capsys.readouterr().out
    rows = [line for line in printed.splitlines() if line.startswith("| oracle |")]
    assert [row.split("|")[2].strip() for row in rows] == list_tasks()
    for task in list_tasks():
        summary = json.loads((out / task / "summary.json").read_text())
        assert summary["task"] == task
        assert summary["splits"]["si"]["success_rate"] == 1.0
        assert summary["splits"]["si"]["mask_iou"] == 1.0
    dataset = next(line.split(": ", 1)[1] for line in printed.splitlines()
                   if line.startswith("dataset: "))
    data = DemoDataset(dataset)
    assert data.parameters["tasks"] == list_tasks()
    assert {ep.task for ep in data.episodes()} <= set(list_tasks())


def test_unknown_task_names_all_among_the_choices(capsys, tmp_path):
    assert main(["eval", "--method", "oracle", "--task", "towel", "--out",
                 str(tmp_path / "x"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "'towel'" in err and "all" in err and len(err.strip().splitlines()) == 1


def test_noop_is_listed(capsys):
    assert main(["list"]) == 0
    assert "noop" in capsys.readouterr().out
