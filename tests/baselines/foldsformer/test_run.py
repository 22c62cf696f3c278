"""Foldsformer end to end on the real simulator (tiny preset): `harness run` builds two
Corner demonstrations, trains the tiny model on them and evaluates the seen-instruction
split, while usi and ut are marked "not applicable" in summary.json, in the printed row
and in `harness table`, never run or scored. The training samples hold the demonstration's
own subgoal frames, and the trained checkpoint acts on a demonstration's observation with
its pick on the cloth mask, its prediction moved by the subgoals."""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.common.data import DemoTorchDataset  # noqa: E402
from baselines.foldsformer.config import PRESETS  # noqa: E402
from baselines.foldsformer.data import FoldsformerSamples  # noqa: E402
from baselines.foldsformer.inputs import (  # noqa: E402
    heights,
    masked_depth,
    stretched,
)
from baselines.foldsformer.method import FoldsformerMethod  # noqa: E402
from harness.cli import main  # noqa: E402
from harness.data import DemoDataset  # noqa: E402
from harness.methods.registry import get_method, list_methods, register_method  # noqa: E402

# trains and evaluates real runs (README, "Tests"); one worker runs the module, so that its
# `run` fixture is made once (pytest-xdist would otherwise give each worker its own)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("foldsformer-run")]


def _harness(*argv: str) -> SimpleNamespace:
    """`harness argv` in this process: its exit code and what it printed."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return SimpleNamespace(code=code, stdout=out.getvalue(), stderr=err.getvalue())


@pytest.fixture(scope="module")
def run(tmp_path_factory, shared_cache):
    """One `harness run` of the tiny preset on all three test splits (its demonstrations
    built, or found in the run's shared cache: tests/conftest.py)."""
    if "foldsformer" not in list_methods():  # an install from before its entry point
        register_method("foldsformer")(FoldsformerMethod)
    tmp = tmp_path_factory.mktemp("foldsformer")
    out = tmp / "run"
    done = _harness("run", "--method", "foldsformer", "--task", "corner", "--preset", "tiny",
                    "--method-preset", "tiny", "--demos", "2", "--episodes", "1",
                    "--split", "si,usi,ut", "--device", "cpu", "--workers", "1",
                    "--no-progress", "--out", str(out), "--cache", str(shared_cache))
    assert done.code == 0, done.stderr[-3000:]
    dataset = next(line.split(": ", 1)[1] for line in done.stdout.splitlines()
                   if line.startswith("dataset: "))
    return SimpleNamespace(out=out, stdout=done.stdout, dataset=DemoDataset(Path(dataset)))


def test_only_the_seen_split_is_run_and_the_others_are_marked_not_applicable(run):
    summary = json.loads((run.out / "summary.json").read_text())
    assert list(summary["splits"]) == ["si"]
    si = summary["splits"]["si"]
    assert si["episodes"] == 1 and si["method_steps"] > 0
    assert si["method_error_episodes"] == 0 and si["refused_steps"] == 0
    reasons = summary["not_applicable_splits"]
    assert list(reasons) == ["usi", "ut"]
    assert reasons == FoldsformerMethod.not_applicable_splits
    records = [json.loads(line) for line in (run.out / "records.jsonl").read_text().splitlines()]
    assert [r["split"] for r in records] == ["si"]  # nothing run, nothing scored
    row = next(line for line in run.stdout.splitlines()
               if line.startswith("| foldsformer | corner |"))
    assert "SI " in row and "USI not applicable" in row and "UT not applicable" in row


def _table_rows(text: str, label: str) -> dict[str, str]:
    """{split group: the first task column of `label`'s row} of a Markdown table (the
    row's title may add the method preset its runs trained, "Foldsformer (tiny)")."""
    rows, group = {}, None
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0].startswith("**"):
            group = cells[0].strip("*")
        elif cells[0] == label or cells[0].startswith(f"{label} ("):
            rows[group] = cells[1].strip("*")  # the best of a column is bold
    return rows


def test_the_table_shows_not_applicable_from_the_summary(run, tmp_path):
    rows = _table_rows(_harness("table", str(run.out)).stdout, "Foldsformer")
    assert rows["Unseen instructions"] == rows["Unseen tasks"] == "--"
    assert rows["Seen instructions"].replace(".", "").isdigit()
    # the summary alone says it: a plugin's run, which the table's built-in list of
    # not-applicable methods does not name, is shown the same way
    plugin = tmp_path / "plugin"
    plugin.mkdir()
    summary = json.loads((run.out / "summary.json").read_text())
    (plugin / "summary.json").write_text(json.dumps({**summary, "method": "goal_plugin"}))
    assert _table_rows(_harness("table", str(plugin)).stdout, "goal_plugin") == rows
    # and a run of only the splits that do not apply is a table, not "no summary"
    (plugin / "summary.json").write_text(json.dumps({**summary, "splits": {}}))
    only = _table_rows(_harness("table", str(plugin)).stdout, "Foldsformer")
    assert only == {"Seen instructions": "?", "Unseen instructions": "--",
                    "Unseen tasks": "--"}


def test_training_samples_hold_the_episodes_own_subgoals(run):
    config = PRESETS["tiny"]
    samples = FoldsformerSamples(DemoTorchDataset(run.dataset, context_frames=0,
                                                  with_subgoals=True, val_fraction=0),
                                 config)
    assert len(samples) > 0
    sample = samples[0]
    _, e, s = samples.base.samples[0]
    episode = run.dataset.episode(e)
    goals = episode.depth_after()
    assert sample["frames"].shape == (1 + config.subgoal_slots, *goals[0].shape)
    assert sample["frames_valid"].sum() == len(goals) == episode.num_steps
    assert np.array_equal(sample["frames"][0].numpy(),
                          heights(episode.steps[s].depth, 1.0, config.height_scale_m))
    for k, goal in enumerate(goals, start=1):
        assert np.array_equal(sample["frames"][k].numpy(),
                              heights(goal, 1.0, config.height_scale_m))


def test_the_checkpoint_acts_on_the_cloth_and_reads_the_subgoals(ff, run):
    policy = get_method("foldsformer").load(run.out / "checkpoint")
    samples = DemoTorchDataset(run.dataset, context_frames=0, with_subgoals=True,
                               val_fraction=0)
    obs = samples.observation(len(samples) - 1)
    assert len(obs.subgoals) == 4
    action = policy.act(obs)
    u, v = action.right.pick
    assert obs.mask[int(v), int(u)]
    other = replace(obs, subgoals=obs.subgoals[::-1])
    assert (ff.logits_of(policy, other) - ff.logits_of(policy, obs)).abs().max() > 0


def test_the_official_samples_augment_only_the_current_frame(run):
    # the paper's inputs at the tiny size: masked depth, the episode's first frame ahead of
    # the stretched subgoals, only the current frame and the labels augmented
    config = replace(PRESETS["tiny"], **{k: getattr(PRESETS["paper"], k) for k in (
        "frame_value", "depth_camera_m", "depth_quantum_m", "subgoal_layout",
        "augment_frames")})
    plain = FoldsformerSamples(DemoTorchDataset(run.dataset, context_frames=0,
                                                with_subgoals=True, val_fraction=0), config)
    moved = FoldsformerSamples(DemoTorchDataset(run.dataset, context_frames=0,
                                                with_subgoals=True, val_fraction=0,
                                                augment=True, seed=1), config)
    value = lambda d: masked_depth(d, 1.0, config.depth_camera_m,  # noqa: E731
                                   config.depth_quantum_m)
    shifted = 0
    for index in range(len(plain)):
        a, b = plain[index], moved[index]
        _, e, s = plain.base.samples[index]
        episode = run.dataset.episode(e)
        sequence = [episode.steps[0].depth, *episode.depth_after()]
        assert a["frames"].shape == (config.frames, *sequence[0].shape)
        assert a["frames_valid"].all()
        for slot, k in enumerate(stretched(len(sequence), config.subgoal_slots + 1), 1):
            assert np.array_equal(a["frames"][slot].numpy(), value(sequence[k]))
        assert np.array_equal(a["frames"][0].numpy(), value(episode.steps[s].depth))
        assert torch.equal(a["frames"][1:], b["frames"][1:])  # the subgoals never move
        shifted += not torch.equal(a["frames"][0], b["frames"][0])
        moved_by = (b["pick_px"] - a["pick_px"])[b["arm_active"]]
        assert moved_by.abs().max() <= 5 + 0.1 * 112 + 1  # +-5 px and +-5 degrees
    assert shifted
