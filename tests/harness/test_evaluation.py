"""The protocol end to end on the real simulator (tiny cloth preset)."""

from __future__ import annotations

import json
import shutil

import pytest

from harness.cli import main
from harness.evaluation import EvalConfig, evaluate
from harness.protocol.records import append_record
from tasks import list_tasks

SPLITS = ("si", "usi", "ut")


def _config(tmp_path, cache, **kw) -> EvalConfig:
    base = dict(method="oracle", task="corner", out=tmp_path / "run", splits=SPLITS, episodes=1,
                seed=0, sim_preset="tiny", cache_dir=cache, progress=False)
    base.update(kw)
    return EvalConfig(**base)


@pytest.mark.slow
@pytest.mark.parametrize("task", list_tasks())
def test_oracle_replays_itself_on_every_split(task, tmp_path, shared_cache):
    summary = evaluate(_config(tmp_path, shared_cache, task=task))
    for split in SPLITS:
        stats = summary["splits"][split]
        assert stats["steps"] > 0, split
        assert stats["success_rate"] == 1.0, (split, stats)
        assert stats["mean_error_m"] == 0.0, (split, stats)
        assert stats["diverged_episodes"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("task", ["corner", "half", "tshirt"])
def test_random_policy_fails(task, tmp_path, shared_cache):
    summary = evaluate(_config(tmp_path, shared_cache, task=task, method="random"))
    steps = sum(s["method_steps"] for s in summary["splits"].values())
    successes = sum(s["method_step_success_rate"] * s["method_steps"]
                    for s in summary["splits"].values())
    assert steps > 0
    assert successes / steps <= 0.2, summary["splits"]
    assert all(s["mean_error_m"] > 0.02 for s in summary["splits"].values())


@pytest.mark.slow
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


def test_a_run_made_under_other_physics_is_refused(tmp_path, shared_cache):
    """The same preset name with other physics (here the guard before glitch_throw_speed
    and glitch_spread) is another run: its records are never resumed or re-summarised."""
    from harness.sim.config import get_preset

    config = _config(tmp_path, shared_cache, splits=("ut",))
    old = dict(config.identity(), sim_config=get_preset("tiny").replace(
        glitch_throw_speed=0.0, glitch_spread=False).key())
    config.out.mkdir(parents=True)
    (config.out / "run.json").write_text(json.dumps(old), encoding="utf-8")
    with pytest.raises(ValueError, match=r"other parameters \(sim_config\)"):
        evaluate(config)


# -- records whose parameters cannot be proven are refused ------------------------------


def _cli_eval(out, cache, method="oracle", episodes=1) -> list[str]:
    return ["eval", "--method", method, "--task", "triangle", "--split", "si", "--episodes",
            str(episodes), "--preset", "tiny", "--out", str(out), "--cache", str(cache),
            "--no-progress"]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory, shared_cache):
    """A finished one-episode oracle run (copied by each test that damages it)."""
    out = tmp_path_factory.mktemp("finished") / "run"
    assert main(_cli_eval(out, shared_cache)) == 0
    return out


def _one_line_refusal(argv, capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_records_without_their_run_json_are_refused(tmp_path, shared_cache, finished_run,
                                                     capsys):
    """Records without their run.json are refused in one line and left untouched, so a
    new method's name is never put over another method's numbers."""
    out = tmp_path / "run"
    shutil.copytree(finished_run, out)
    (out / "run.json").unlink()
    records, summary = (out / "records.jsonl").read_bytes(), (out / "summary.json").read_bytes()
    err = _one_line_refusal(_cli_eval(out, shared_cache, method="random", episodes=2), capsys)
    assert err == (f"harness: error: {out / 'records.jsonl'} has no run.json beside it, so "
                   "the parameters of its records cannot be proven; choose another --out or "
                   "delete it")
    assert (out / "records.jsonl").read_bytes() == records
    assert (out / "summary.json").read_bytes() == summary
    assert not (out / "run.json").exists()


@pytest.mark.parametrize(("damage", "message"), [
    ("list", "line 2 is a JSON list, not an episode record"),
    ("no_steps", "line 2 is not an episode record: 'steps' is missing or not a list"),
    ("utf8", "is not UTF-8 text (line 2, byte"),
    ("other_run", "line 2 was written by another run"),
    ("other_episode", "line 2 is episode si/7, which this run does not have"),
])
def test_foreign_or_malformed_records_are_one_line_errors(tmp_path, shared_cache, finished_run,
                                                          capsys, damage, message):
    """Foreign or malformed records are refused in one line naming the line, not with a
    traceback."""
    out = tmp_path / "run"
    shutil.copytree(finished_run, out)
    records = out / "records.jsonl"
    record = json.loads(records.read_text())
    foreign = {"other_run": {"run": "0" * 16}, "other_episode": {"episode": 7}}
    if damage in foreign:  # a well-chained record, so that the run check is what refuses it
        append_record(records, {**record, **foreign[damage]})
    else:
        line = {"list": b"[1, 2, 3]\n",
                "no_steps": json.dumps({k: v for k, v in record.items() if k != "steps"})
                .encode() + b"\n",
                "utf8": b'{"split": "\xff"}\n'}[damage]
        with open(records, "ab") as handle:
            handle.write(line)
    err = _one_line_refusal(_cli_eval(out, shared_cache), capsys)
    assert err.startswith(f"harness: error: {records}") and message in err, err
