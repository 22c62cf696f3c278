"""`--executor ray` on a real Ray of this machine (`ray.init(num_cpus=2)`): the same bits.

Every check compares a Ray run with a local run of the same parameters, byte for byte:
evaluation (each way a method's steps are answered: in the server for the oracle, by a
per-episode policy for `random`, by a policy actor for the batched plugin), the oracle
references and initial states computed on Ray, demonstrations, and training through the
shared trainer in a Ray task, killed-and-resumed as locally. Tiny preset, few episodes.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import tempfile
from pathlib import Path

import pytest

from harness.cli import main

ray = pytest.importorskip("ray")
# one Ray at a time (`pytest --dist loadgroup`); minutes of real Ray (README, "Tests")
pytestmark = [pytest.mark.xdist_group("ray"), pytest.mark.slow]


@pytest.fixture(scope="module")
def local_ray(plugin_env):
    """Ray on this machine, two CPUs, its workers able to import the test plugins."""
    # a short directory: Ray's socket paths must fit in 107 bytes
    temp = tempfile.mkdtemp(prefix="fh-ray-", dir="/tmp")
    token = os.path.join(temp, "auth_token")  # Ray's token authentication, this Ray only
    Path(token).write_text(secrets.token_hex(32))
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("PYTHONPATH", plugin_env["PYTHONPATH"])  # Ray's workers inherit it
        patch.syspath_prepend(plugin_env["PYTHONPATH"].split(os.pathsep)[0])
        patch.setenv("RAY_AUTH_TOKEN_PATH", token)
        patch.setenv("RAY_USAGE_STATS_ENABLED", "0")
        try:
            ray.init(num_cpus=2, include_dashboard=False, _temp_dir=temp)
            yield
        finally:
            ray.shutdown()
            shutil.rmtree(temp, ignore_errors=True)


def _eval(method: str, out: Path, cache: Path, *extra: str) -> int:
    return main(["eval", "--method", method, "--task", "triangle", "--split", "si,ut",
                 "--episodes", "1", "--preset", "tiny", "--out", str(out),
                 "--cache", str(cache), "--workers", "2", *extra])


def _sorted_lines(path: Path) -> list[str]:
    """The records, digests left out: lines come in finishing order and each digest chains
    to the line before it (harness/protocol/records.py), so only the content is order-free."""
    return sorted(json.dumps({k: v for k, v in json.loads(line).items() if k != "digest"},
                             sort_keys=True) for line in path.read_text().splitlines())


@pytest.mark.parametrize("method", ["random", "batched_centre", "oracle"])
def test_a_ray_evaluation_is_the_local_one_byte_for_byte(method, local_ray, tmp_path,
                                                           shared_cache, capsys):
    assert _eval(method, tmp_path / "local", shared_cache, "--no-progress") == 0
    # random: a fresh cache, so the references and initial states are computed on Ray
    cache = tmp_path / "ray-cache" if method == "random" else shared_cache
    assert _eval(method, tmp_path / "ray", cache, "--executor", "ray") == 0
    err = capsys.readouterr().err
    assert f"{method} on triangle: 100%" in err  # the run's progress bar, as locally
    assert "ray: 2 episodes ran on 1 node" in err
    local, remote = tmp_path / "local", tmp_path / "ray"
    assert (remote / "summary.json").read_bytes() == (local / "summary.json").read_bytes()
    assert _sorted_lines(remote / "records.jsonl") == _sorted_lines(local / "records.jsonl")
    summary = json.loads((remote / "summary.json").read_text())
    assert summary["splits"]["si"]["steps"] == 2 and summary["splits"]["ut"]["steps"] == 2
    timed = [json.loads(line) for line in (remote / "timings.jsonl").read_text().splitlines()]
    assert len(timed) == 2 and all(t["episode_seconds"] > 0 for t in timed)
    if method != "oracle":  # the oracle acts inside its server: nothing times its acts
        assert all(len(t["act_seconds"]) >= 1 for t in timed)
    if method == "random":
        references = sorted((cache / "references" / "triangle").glob("*.npz"))
        assert len(references) == 2
        for reference in references:
            assert reference.read_bytes() == (
                shared_cache / "references" / "triangle" / reference.name).read_bytes()


def _files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_ray_demonstrations_are_the_local_dataset(local_ray, tmp_path, shared_cache):
    common = ["demos", "--task", "triangle", "--episodes", "2", "--preset", "tiny",
              "--cache", str(shared_cache), "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "local")]) == 0
    assert main([*common, "--out", str(tmp_path / "ray"), "--executor", "ray"]) == 0
    assert _files(tmp_path / "ray") == _files(tmp_path / "local")


def _train(out: Path, cache: Path, epochs: int, *extra: str) -> int:
    return main(["train", "--method", "tiny_heatmap", "--task", "triangle", "--episodes", "2",
                 "--preset", "tiny", "--device", "cpu", "--method-config",
                 json.dumps({"epochs": epochs}), "--out", str(out), "--cache", str(cache),
                 "--no-progress", *extra])


def test_training_in_a_ray_task_resumes_to_the_local_weights(local_ray, tmp_path,
                                                             shared_cache):
    """The shared trainer in a Ray task: one epoch, then a second run of two epochs
    resumes from its checkpoint, and the weights are those of two local epochs."""
    pytest.importorskip("torch")
    assert _train(tmp_path / "local", shared_cache, 2) == 0
    remote = tmp_path / "ray"
    assert _train(remote, shared_cache, 1, "--executor", "ray") == 0
    first = (remote / "log.csv").read_text()
    assert _train(remote, shared_cache, 2, "--executor", "ray") == 0
    log = (remote / "log.csv").read_text()
    assert log.startswith(first) and len(log) > len(first)  # resumed, not restarted
    assert log == (tmp_path / "local" / "log.csv").read_text()
    weights = "policy/model.safetensors"
    assert (remote / weights).read_bytes() == (tmp_path / "local" / weights).read_bytes()
    assert (remote / "checkpoints" / "last" / "model.safetensors").exists()
    training = json.loads((remote / "training.json").read_text())
    assert training["config"]["epochs"] == 2
