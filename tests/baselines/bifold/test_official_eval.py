"""`harness eval --checkpoint FILE.pth`: weights saved the way BiFold's official code saves
them (tests/baselines/bifold/official_state.py) evaluate an episode through the command
line, and a file with a wrong key is refused in one line before any episode runs."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import asdict

import torch


def _eval(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", "eval", "--method", "bifold",
                           "--task", "corner", "--split", "si", "--episodes", "1",
                           "--preset", "tiny", "--workers", "1", "--no-progress", *args],
                          capture_output=True, text=True)


def test_official_weights_evaluate_through_the_command_line(tmp_path, bf):
    config = bf.official.official_config()
    weights = tmp_path / "last.pth"
    bf.official.write_official_checkpoint(weights, config)
    out = tmp_path / "eval"
    # the reduced architecture: every field, over the paper preset the file defaults to
    run = _eval("--checkpoint", str(weights), "--method-config",
                json.dumps(asdict(config)), "--out", str(out), "--cache",
                str(tmp_path / "cache"))
    assert run.returncode == 0, run.stderr
    summary = json.loads((out / "summary.json").read_text())
    split = summary["splits"]["si"]
    assert split["method_steps"] >= 1 and split["method_error_episodes"] == 0
    assert split["refused_steps"] == 0
    assert summary["checkpoint"] == str(weights)
    assert summary["training"]["note"] == "weights saved by the method's official code"
    digest = summary["training"]["checkpoint_sha256"]
    assert len(digest) == 64
    identity = json.loads((out / "run.json").read_text())
    assert identity["checkpoint_sha256"] == digest
    assert identity["method_config"]["fusion_block"] == "official"

    # a renamed key: refused in one line naming it, and no run directory is left
    state = torch.load(weights, weights_only=False)
    state["model"]["decoder_pick.bogus"] = state["model"].pop("text_token")
    broken = tmp_path / "broken.pth"
    torch.save(state, broken)
    refused = _eval("--checkpoint", str(broken), "--method-config",
                    json.dumps(asdict(config)), "--out", str(tmp_path / "refused"),
                    "--cache", str(tmp_path / "cache"))
    assert refused.returncode == 2
    err = refused.stderr.strip()
    assert len(err.splitlines()) == 1, err
    assert "unexpected key 'decoder_pick.bogus'" in err, err
    assert not (tmp_path / "refused").exists()
