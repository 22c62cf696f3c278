"""Golden bytes: what the code computes under today's cache keys, pinned.

Initial states, oracle references, demonstrations and run directories are cached under
keys of their parameters and of two revisions of the code, SIM_BEHAVIOUR_REVISION
(harness/sim/config.py) and DEMO_GENERATOR_REVISION (harness/protocol/revisions.py). A change of
the code that changes those bytes under the same key would let every old cache pass as
the new code's. These tests fail then. A deliberate change bumps a revision, which changes
every key it covers, and regenerates the goldens in the same commit:

    python tests/golden/test_behaviour_goldens.py

(docs/simulator.md, "Changing behaviour"). The goldens are exact bytes: they also move
with the PyBullet or numpy build, which the JSON file records beside them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import harness.protocol.revisions as revisions
import harness.sim.config as sim_config
from harness.camera import Camera
from harness.data import DemoDataset, software_versions
from harness.protocol.episodes import RolloutSpec, rollout
from harness.sim.isolation import run_isolated
from harness.util.jsonvalues import parameters_digest
from tasks import SPLITS, get_task, list_tasks

GOLDENS = Path(__file__).with_name("behaviour_goldens.json")
REGENERATE = "python tests/golden/test_behaviour_goldens.py"
PRESET = "tiny"
PLAN_SEEDS = range(10)  # plans are pure data: many are cheap
DATASET_TASK, DATASET_EPISODES = "corner", 2
SUBPROCESS_LIMIT_S = 900  # a tiny 2-episode dataset takes ~30 s alone; the cores are shared


def made_at() -> dict:
    """What the goldens belong to: the revisions and the tiny preset's physics key."""
    return {"sim_revision": sim_config.SIM_BEHAVIOUR_REVISION,
            "generator_revision": revisions.DEMO_GENERATOR_REVISION,
            "tiny_sim_key": parameters_digest(sim_config.get_preset(PRESET).key())[:16]}


def _feed(h: Any, value: object) -> None:
    """Hash `value` exactly: arrays by dtype, shape and bytes, floats by repr."""
    if isinstance(value, np.ndarray):
        h.update(f"a{value.dtype.str}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        h.update(f"d{type(value).__name__}".encode())
        for f in dataclasses.fields(value):
            h.update(f.name.encode())
            _feed(h, getattr(value, f.name))
    elif isinstance(value, dict):
        h.update(f"m{len(value)}".encode())
        for k in sorted(value):
            h.update(repr(k).encode())
            _feed(h, value[k])
    elif isinstance(value, (list, tuple)):
        h.update(f"l{len(value)}".encode())
        for v in value:
            _feed(h, v)
    else:
        h.update(f"v{value!r}".encode())


def digest(*values: object) -> str:
    h = hashlib.sha256()
    for v in values:
        _feed(h, v)
    return h.hexdigest()[:16]


def plans_digest() -> str:
    """Every task's plans of every split for a few seeds (instructions, geometry, draws)."""
    return digest([get_task(t).plan(s, k).to_dict()
                   for t in list_tasks() for s in SPLITS for k in PLAN_SEEDS])


def oracle_digest(task: str) -> str:
    """The oracle's `si` seed 0 episode on the tiny preset, in a fresh process: the cloth
    before and after every step, the oracle's pixels, the final depth and mask."""
    spec = RolloutSpec.oracle(get_task(task).plan("si", 0), PRESET, Camera(), None)
    result = run_isolated(rollout, spec)
    steps = [(s.index, s.pick_px, s.place_px, s.positions_after, s.mask_after)
             for s in result.steps]
    final = result.final_frame
    return digest(result.initial_positions, steps, final.depth if final else None,
                  final.mask if final else None, result.diverged)


def start_dataset(root: Path) -> subprocess.Popen:
    """`harness demos` of a two-episode tiny dataset in a fresh process, own cache."""
    args = [sys.executable, "-m", "harness.cli", "demos", "--task", DATASET_TASK,
            "--episodes", str(DATASET_EPISODES), "--preset", PRESET, "--workers", "1",
            "--cache", str(root / "cache"), "--out", str(root / "dataset"), "--no-progress"]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def finish_dataset(proc: subprocess.Popen, root: Path) -> Path:
    output, _ = proc.communicate(timeout=SUBPROCESS_LIMIT_S)
    assert proc.returncode == 0, output
    return root / "dataset"


def dataset_digest(path: Path) -> str:
    """The decoded content (parameters and every episode), not the compressed files,
    whose bytes also depend on the zarr and codec versions."""
    data = DemoDataset(path)
    data.verify_files()
    return digest(data.parameters, list(data.episodes()))


def _files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _goldens() -> dict:
    """The pinned goldens; a failure (with the command to regenerate them) when they were
    made for other revisions or another tiny preset, before anything is simulated."""
    goldens = json.loads(GOLDENS.read_text(encoding="utf-8"))
    if goldens["made_at"] != made_at():
        pytest.fail(f"{GOLDENS.name} was made at {goldens['made_at']}, the code is at "
                    f"{made_at()}: after a deliberate change of behaviour (a bumped revision "
                    f"or new tiny preset fields), regenerate the goldens: {REGENERATE}",
                    pytrace=False)
    return goldens


def _check(what: str, got: str, pinned: str, goldens: dict) -> None:
    if got == pinned:
        return
    pytest.fail(
        f"{what} changed its bytes (digest {got}, pinned {pinned}) under the same cache keys "
        f"({made_at()}), so caches made before would pass as this code's. If the change is "
        "meant, bump SIM_BEHAVIOUR_REVISION in harness/sim/config.py (the simulator) or "
        "DEMO_GENERATOR_REVISION in harness/protocol/revisions.py (task plans, oracle, episode "
        f"loop, dataset writer), then regenerate the goldens: {REGENERATE} (docs/simulator.md, "
        f"'Changing behaviour'). Goldens made with {goldens['versions']}, this run has "
        f"{_versions()}.", pytrace=False)


def _versions() -> dict[str, str]:
    return {k: v for k, v in software_versions().items() if k in ("numpy", "pybullet")}


def test_task_plans_are_the_pinned_ones():
    goldens = _goldens()
    _check("the task plans", plans_digest(), goldens["plans"], goldens)


@pytest.mark.parametrize("task", ["corner", "triangle", "half", "tshirt", "trousers"])
def test_oracle_episode_is_the_pinned_one(task):
    goldens = _goldens()
    _check(f"the oracle's {task} si seed 0 episode on {PRESET}", oracle_digest(task),
           goldens["oracle"][task], goldens)


@pytest.mark.slow
def test_dataset_is_the_same_in_two_fresh_processes_and_pinned(tmp_path):
    """Two `harness demos` processes, each with its own empty cache (initial states
    settled anew), write the same files byte for byte; the content is the pinned one."""
    goldens = _goldens()
    roots = [tmp_path / "a", tmp_path / "b"]
    procs = [start_dataset(root) for root in roots]
    first, second = (finish_dataset(p, r) for p, r in zip(procs, roots, strict=True))
    files = _files(first)
    assert files and files == _files(second)
    _check(f"the {DATASET_EPISODES}-episode {DATASET_TASK} dataset on {PRESET}",
           dataset_digest(first), goldens["dataset"], goldens)


def regenerate() -> None:
    """Compute every golden under the current code and write them (the command above)."""
    oracle = {task: oracle_digest(task) for task in list_tasks()}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        dataset = dataset_digest(finish_dataset(start_dataset(root), root))
    goldens = {"made_at": made_at(), "versions": _versions(), "plans": plans_digest(),
               "oracle": dict(sorted(oracle.items())), "dataset": dataset}
    GOLDENS.write_text(json.dumps(goldens, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {GOLDENS}: {json.dumps(goldens)}")


if __name__ == "__main__":
    regenerate()
