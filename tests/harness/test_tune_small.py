"""benchmarks/tune_small.py: the recipe and the trials beyond it, trained for real on a
tiny dataset, measured on held-out demonstrations, recorded once and never re-run, and
the budget of 3 refused beyond it."""

from __future__ import annotations

import json

import pytest

from harness.demos import DemoConfig, generate_demos
from tests.harness.conftest import script_module

pytest.importorskip("torch")


def _module():
    return script_module("benchmarks/tune_small.py")


@pytest.mark.slow
def test_trials_are_trained_measured_recorded_and_kept(tmp_path, shared_cache, monkeypatch):
    tune_small = _module()
    dataset = generate_demos(DemoConfig(task="corner", episodes=4, sim_preset="tiny",
                                        cache_dir=shared_cache, progress=False))
    out, work = tmp_path / "tuning", tmp_path / "work"
    base = {"val_fraction": 0.5}  # two of the four episodes held out
    trials = [("fast", {"lr": 1e-2})]
    record = tune_small.tune("bifold", dataset, trials, work, out, 0, "cpu", "tiny", base)
    assert [t["name"] for t in record["trials"]] == ["recipe", "fast"]
    assert record["chosen"] in ("recipe", "fast")
    for t in record["trials"]:
        assert t["heldout_episodes"] == 2 and t["heldout"]["all"]["steps"] > 0
        assert t["score"] == tune_small.score({"tasks": t["heldout"]})
        training = json.loads((work / "bifold" / t["name"] / "training.json").read_text())
        assert training["config"]["val_fraction"] == 0.5
        assert training["config"]["lr"] == (1e-2 if t["name"] == "fast" else 1e-3)
    assert json.loads((out / "bifold.json").read_text()) == record

    # a finished trial is not run again; a fourth trial beyond the recipe is refused
    ran = []
    monkeypatch.setattr(tune_small, "_run", ran.append)
    assert tune_small.tune("bifold", dataset, trials, work, out, 0, "cpu", "tiny",
                           base) == record and ran == []
    more = [(f"t{i}", {"lr": 10.0 ** -i}) for i in range(3)]
    with pytest.raises(SystemExit, match="the budget is 3"):
        tune_small.tune("bifold", dataset, more, work, out, 0, "cpu", "tiny", base)
    with pytest.raises(SystemExit, match="was run with"):
        tune_small.tune("bifold", dataset, [("fast", {"lr": 0.5})], work, out, 0, "cpu",
                        "tiny", base)

    rows = tune_small.table(out).splitlines()
    assert len(rows) == 4 and "| bifold | the recipe |" in rows[2]
    assert "`lr` 0.01" in rows[3] and rows[2 + (record["chosen"] == "fast")].endswith("yes |")
