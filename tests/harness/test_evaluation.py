"""The protocol end to end on the real simulator (tiny cloth preset)."""

from __future__ import annotations

import pytest

from harness.evaluation import EvalConfig, evaluate
from tasks import list_tasks

SPLITS = ("si", "usi", "ut")


def _config(tmp_path, cache, **kw) -> EvalConfig:
    base = dict(method="oracle", task="corner", out=tmp_path / "run", splits=SPLITS, episodes=1,
                seed=0, sim_preset="tiny", cache_dir=cache, progress=False)
    base.update(kw)
    return EvalConfig(**base)


@pytest.mark.parametrize("task", list_tasks())
def test_oracle_replays_itself_on_every_split(task, tmp_path, shared_cache):
    summary = evaluate(_config(tmp_path, shared_cache, task=task))
    for split in SPLITS:
        stats = summary["splits"][split]
        assert stats["steps"] > 0, split
        assert stats["success_rate"] == 1.0, (split, stats)
        assert stats["mean_error_m"] == 0.0, (split, stats)
        assert stats["diverged_episodes"] == 0


@pytest.mark.parametrize("task", ["corner", "half", "tshirt"])
def test_random_policy_fails(task, tmp_path, shared_cache):
    summary = evaluate(_config(tmp_path, shared_cache, task=task, method="random"))
    steps = sum(s["method_steps"] for s in summary["splits"].values())
    successes = sum(s["method_step_success_rate"] * s["method_steps"]
                    for s in summary["splits"].values())
    assert steps > 0
    assert successes / steps <= 0.2, summary["splits"]
    assert all(s["mean_error_m"] > 0.02 for s in summary["splits"].values())


def test_displaced_oracle_fails_with_larger_error(tmp_path, shared_cache):
    """The metric separates the expert from a near miss: a 4 cm pick displacement."""
    exact = evaluate(_config(tmp_path, shared_cache, splits=("si",), episodes=2))
    shifted = evaluate(_config(tmp_path, shared_cache, splits=("si",), episodes=2,
                               out=tmp_path / "shifted",
                               method_config={"pick_offset_m": 0.04}))
    assert exact["splits"]["si"]["success_rate"] == 1.0
    assert shifted["splits"]["si"]["success_rate"] < 0.5, shifted["splits"]["si"]
    assert shifted["splits"]["si"]["mean_error_m"] > exact["splits"]["si"]["mean_error_m"] + 0.0125


def test_resuming_into_a_run_with_other_parameters_is_refused(tmp_path, shared_cache):
    evaluate(_config(tmp_path, shared_cache, splits=("ut",)))
    with pytest.raises(ValueError, match="other parameters"):
        evaluate(_config(tmp_path, shared_cache, splits=("ut",), seed=5))
