"""No number without a model, and no run from bad input: each refusal is one line, before
any episode runs, and leaves no --out behind (README, "Refused runs")."""

from __future__ import annotations

import json
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from harness.cli import main
from harness.methods.base import Method, Policy
from harness.methods.registry import register_method
from harness.types import Action, Observation


class _CentrePolicy(Policy):
    def act(self, observation: Observation) -> Action:
        rows, cols = np.nonzero(observation.mask)
        return Action.single((cols.mean() + 0.5, rows.mean() + 0.5), (112.0, 112.0))


@register_method("test_untrained_learner")
class _Learner(Method):
    """A learned method whose `load` reads a file its training would write."""

    description = "test: a learned method"
    needs_training = True
    loaded: ClassVar[list[str]] = []

    def build(self, config, seed) -> Policy:
        return _CentrePolicy()

    def load(self, directory, seed: int = 0) -> Policy:
        weights = Path(directory) / "weights.json"
        json.loads(weights.read_text())  # a broken checkpoint raises here
        type(self).loaded.append(str(directory))
        return _CentrePolicy()


def _refused(argv: list[str], capsys) -> str:
    """`harness argv`: exit 2 with one line on stderr, which is returned."""
    assert main([*argv, "--no-progress"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("harness: error: "), captured.err
    return lines[0].removeprefix("harness: error: ")


def _eval(out: Path, cache: Path, *extra: str) -> list[str]:
    return ["eval", "--task", "corner", "--preset", "tiny", "--episodes", "1", "--split", "si",
            "--workers", "1", "--out", str(out), "--cache", str(cache), *extra]


def test_a_learned_method_without_a_checkpoint_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    err = _refused(["eval", "--method", "bifold", "--task", "corner", "--preset", "tiny",
                    "--episodes", "1", "--out", str(out), "--cache", str(tmp_path / "c")],
                   capsys)
    assert "needs training and no --checkpoint was given" in err
    assert "--allow-untrained" in err and "harness train --method bifold" in err
    assert not out.exists() and not (tmp_path / "c").exists()


def test_a_missing_or_broken_checkpoint_is_refused_before_any_episode(tmp_path, capsys):
    out = tmp_path / "o"
    err = _refused(_eval(out, tmp_path / "c", "--method", "bifold", "--checkpoint",
                         str(tmp_path / "nonexistent")), capsys)
    assert err == (f"--checkpoint {tmp_path / 'nonexistent'} does not exist; give the "
                   "directory that `harness train --method bifold` wrote, or a state_dict "
                   "file saved by the method's official code")
    a_file = tmp_path / "weights.pth"
    a_file.write_bytes(b"not weights")
    err = _refused(_eval(out, tmp_path / "c", "--method", "test_untrained_learner",
                         "--checkpoint", str(a_file)), capsys)
    assert err == (f"--checkpoint {a_file} is a file, and method 'test_untrained_learner' "
                   "converts no official weights; give the directory that `harness train "
                   "--method test_untrained_learner` wrote")
    err = _refused(_eval(out, tmp_path / "c", "--method", "bifold", "--method-preset", "tiny",
                         "--checkpoint", str(a_file)), capsys)
    assert err.startswith(f"method 'bifold' could not load --checkpoint {a_file}: "
                          f"OfficialWeightsError: {a_file} is not a torch weights file")
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "weights.json").write_text("{not json")
    err = _refused(_eval(out, tmp_path / "c", "--method", "test_untrained_learner",
                         "--checkpoint", str(broken)), capsys)
    assert err.startswith(f"method 'test_untrained_learner' could not load --checkpoint "
                          f"{broken}: JSONDecodeError: ")
    assert not out.exists()


def test_a_checkpoint_given_to_a_scripted_method_is_refused(tmp_path, capsys):
    err = _refused(_eval(tmp_path / "o", tmp_path / "c", "--method", "noop", "--checkpoint",
                         str(tmp_path)), capsys)
    assert err == f"method 'noop' is scripted and loads no checkpoint; drop --checkpoint {tmp_path}"


@pytest.mark.parametrize(("extra", "message"), [
    (["--split", ""], "--split names no split; valid splits: si, usi, ut"),
    (["--split", "si,si"], "--split names 'si' twice (si,si); give each split once (valid "
                           "splits: si, usi, ut)"),
    (["--episodes", "100000000"], "--episodes must be at most 10000, got 100000000"),
    (["--seed", "-5"], "--seed must be an integer >= 0, got -5"),
])
def test_bad_eval_input_is_one_line_and_leaves_nothing(extra, message, tmp_path, capsys):
    out = tmp_path / "o"
    argv = [a for a in _eval(out, tmp_path / "c", "--method", "noop") if a != "--split"]
    argv.remove("si")  # the parametrised --split replaces the default one
    assert _refused([*argv, *extra], capsys) == message
    assert not out.exists() and not (tmp_path / "c").exists()


@pytest.mark.parametrize(("extra", "message"), [
    (["--demos", "-3"], "--demos must be at least 1, got -3"),
    (["--demos", "100001"], "--demos must be at most 10000, got 100001"),
    (["--seed", "-5"], "--seed must be an integer >= 0, got -5"),
    (["--split", "si,,si"], "--split names 'si' twice (si,si); give each split once (valid "
                            "splits: si, usi, ut)"),
])
def test_bad_run_input_names_its_own_flag_and_leaves_nothing(extra, message, tmp_path,
                                                             capsys):
    out = tmp_path / "o"
    argv = ["run", "--method", "noop", "--task", "corner", "--preset", "tiny", "--out",
            str(out), "--cache", str(tmp_path / "c"), *extra]
    assert _refused(argv, capsys) == message
    assert not out.exists() and not (tmp_path / "c").exists()


def test_a_foreign_summary_in_out_is_refused_and_kept(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text('{"theirs": true}\n')
    err = _refused(_eval(out, tmp_path / "c", "--method", "noop"), capsys)
    assert err == (f"{out / 'summary.json'} has no run.json beside it, so it is not a run of "
                   "this harness and would be overwritten; choose another --out or delete it")
    assert (out / "summary.json").read_text() == '{"theirs": true}\n'
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


def test_allow_untrained_runs_and_says_untrained_everywhere(tmp_path, shared_cache, capsys):
    out = tmp_path / "o"
    code = main([*_eval(out, shared_cache, "--method", "test_untrained_learner",
                        "--allow-untrained"), "--no-progress"])
    printed = capsys.readouterr().out
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["untrained"] is True and summary["checkpoint"] is None
    assert "| test_untrained_learner (untrained) | corner |" in printed
    trained = tmp_path / "trained"
    trained.mkdir()
    (trained / "weights.json").write_text("{}")
    _Learner.loaded.clear()
    assert main([*_eval(tmp_path / "o2", shared_cache, "--method", "test_untrained_learner",
                        "--checkpoint", str(trained)), "--no-progress"]) == 0
    assert _Learner.loaded, "the checkpoint was loaded"
    assert "untrained" not in json.loads((tmp_path / "o2" / "summary.json").read_text())


def test_a_torn_checkpoint_to_resume_is_one_line(tmp_path, shared_cache, capsys):
    """`harness train` into a directory whose last checkpoint lost its files: the trainer's
    refusal (baselines/common/trainer.py) reaches the user as one line, not a traceback."""
    out = tmp_path / "train"
    (out / "checkpoints" / "last").mkdir(parents=True)
    message = _refused(["train", "--method", "bifold", "--method-preset", "tiny", "--task",
                        "corner", "--episodes", "1", "--preset", "tiny", "--out", str(out),
                        "--cache", str(shared_cache)], capsys)
    assert message.startswith("cannot resume: incomplete checkpoint "), message
    assert "missing config.json" in message
