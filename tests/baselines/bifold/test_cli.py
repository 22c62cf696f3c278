"""BiFold end to end through the command line: `harness run` (in this process) builds two
tiny corner demonstrations, or finds them in the run's shared cache (tests/conftest.py),
trains the tiny preset on them through the shared trainer, and evaluates one episode; the
checkpoint it leaves then loads and acts on a demonstration's observation (the tiny
simulator preset; about 25 s on 2 cores)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from baselines.bifold.config import PRESETS  # noqa: E402
from baselines.common.data import DemoTorchDataset  # noqa: E402
from harness.cli import main  # noqa: E402
from harness.data import DemoDataset  # noqa: E402
from harness.methods.registry import get_method  # noqa: E402


@pytest.mark.slow
def test_run_trains_and_evaluates_the_tiny_preset(tmp_path, shared_cache, capsys):
    out = tmp_path / "run"
    code = main(["run", "--method", "bifold", "--task", "corner", "--preset", "tiny",
                 "--method-preset", "tiny", "--demos", "2", "--episodes", "1", "--split", "si",
                 "--device", "cpu", "--workers", "1", "--no-progress", "--out", str(out),
                 "--cache", str(shared_cache)])
    done = capsys.readouterr()
    assert code == 0, done.err[-3000:]
    assert any(line.startswith("| bifold | corner |") for line in done.out.splitlines())

    checkpoint = out / "checkpoint"
    assert (checkpoint / "policy" / "model.safetensors").exists()
    assert (checkpoint / "checkpoints" / "last" / "model.safetensors").exists()
    training = json.loads((checkpoint / "training.json").read_text())
    assert training["config"] == asdict(PRESETS["tiny"])
    si = json.loads((out / "summary.json").read_text())["splits"]["si"]
    assert si["episodes"] == 1 and si["method_steps"] > 0
    assert si["method_error_episodes"] == 0 and si["refused_steps"] == 0

    dataset = next(line.split(": ", 1)[1] for line in done.out.splitlines()
                   if line.startswith("dataset: "))
    samples = DemoTorchDataset(DemoDataset(Path(dataset)), context_frames=3)
    assert len(samples) > 0
    policy = get_method("bifold").load(checkpoint)
    obs = samples.observation(len(samples) - 1)
    action = policy.act(obs)
    u, v = action.right.pick
    assert obs.mask[int(v), int(u)]
