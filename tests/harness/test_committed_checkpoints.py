"""Every committed `small` checkpoint (results/checkpoints/<method>-small, a release of
`harness export`) evaluates to its committed Table I records: `harness eval --checkpoint`
on two Half episodes of the seen split gives, step for step, the records of those seeds
in results/table1/<method>-half-si/records.jsonl (the run's own identity and digest aside,
since the run named 50 episodes)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.cli import main
from tests.harness.conftest import REPO

pytest.importorskip("torch")

CHECKPOINTS = REPO / "results" / "checkpoints"
TABLE1 = REPO / "results" / "table1"
TASK, SPLIT, EPISODES = "half", "si", 2
RUN_FIELDS = ("run", "digest")  # what names the run, not the episode


def committed() -> list[str]:
    return sorted(p.name.removesuffix("-small") for p in CHECKPOINTS.glob("*-small")
                  if p.is_dir())


def episode_records(path: Path, seeds: range) -> dict[int, dict]:
    records = {}
    for line in path.read_text().splitlines():
        record = json.loads(line)
        if record["split"] == SPLIT and record["seed"] in seeds:
            records[record["seed"]] = {k: v for k, v in record.items() if k not in RUN_FIELDS}
    return records


@pytest.mark.slow
@pytest.mark.parametrize("method", committed())
def test_a_committed_checkpoint_evaluates_to_its_committed_records(method, tmp_path,
                                                                   shared_cache):
    if method == "deng":
        pytest.importorskip("torch_geometric")
    run = TABLE1 / f"{method}-{TASK}-{SPLIT}"
    assert (run / "records.jsonl").is_file(), f"{method}-small is committed without {run}"
    summary = json.loads((run / "summary.json").read_text())
    out = tmp_path / "eval"
    assert main(["eval", "--method", method, "--task", TASK, "--split", SPLIT,
                 "--episodes", str(EPISODES), "--checkpoint", str(CHECKPOINTS / f"{method}-small"),
                 "--preset", summary["sim_preset"], "--workers", "2", "--cache",
                 str(shared_cache), "--no-progress", "--out", str(out)]) == 0
    seeds = range(EPISODES)
    assert episode_records(out / "records.jsonl", seeds) == \
        episode_records(run / "records.jsonl", seeds)
