"""Episode servers: the same bits with any --workers and any batching (tiny preset)."""

from __future__ import annotations

import json

import pytest

from harness.cli import main


def _eval(out, cache, method: str, workers: int) -> int:
    """`harness eval` in this process (the test plugin on sys.path: the `plugins` fixture)."""
    return main(["eval", "--method", method, "--task", "corner", "--split", "si,ut",
                 "--episodes", "2", "--preset", "tiny", "--out", str(out), "--cache",
                 str(cache), "--no-progress", "--workers", str(workers)])


@pytest.mark.slow
def test_results_do_not_depend_on_workers_or_batching(tmp_path, shared_cache, plugins):
    one = _eval(tmp_path / "w1", shared_cache, "batched_centre", 1)
    two = _eval(tmp_path / "w2", shared_cache, "batched_centre", 2)
    assert one == 0 and two == 0, (one, two)
    # records in finishing order, each digest chained to the line before: compare content
    records = [sorted(json.dumps({k: v for k, v in json.loads(line).items() if k != "digest"},
                                 sort_keys=True)
                      for line in (tmp_path / d / "records.jsonl").read_text().splitlines())
               for d in ("w1", "w2")]
    assert records[0] == records[1]
    summaries = [(tmp_path / d / "summary.json").read_text() for d in ("w1", "w2")]
    assert summaries[0] == summaries[1]


# -- in process: the policy is built once and sees batches of waiting episodes ----------

import numpy as np  # noqa: E402

from harness.executors.episode_servers import run_episodes  # noqa: E402
from harness.methods.base import Method, Policy  # noqa: E402
from harness.methods.registry import register_method  # noqa: E402
from harness.protocol.episodes import RolloutSpec  # noqa: E402
from harness.types import Action, Observation  # noqa: E402
from tasks import get_task  # noqa: E402

BUILT: list[_CountingPolicy] = []


class _CountingPolicy(Policy):
    def __init__(self) -> None:
        self.batches: list[int] = []

    def act(self, observation: Observation) -> Action:
        rows, cols = np.nonzero(observation.mask)
        return Action.single((cols.mean() + 0.5, rows.mean() + 0.5), (112.0, 112.0))

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        self.batches.append(len(observations))
        return [self.act(o) for o in observations]


@register_method("test_counting")
class _Counting(Method):
    batched = True
    context_frames = 0

    def build(self, config, seed) -> Policy:
        BUILT.append(_CountingPolicy())
        return BUILT[-1]


def test_one_policy_acts_on_batches_and_gives_the_same_results(shared_cache):
    plans = [get_task("triangle").plan("si", seed) for seed in range(3)]
    specs = [RolloutSpec(plan=p, method="test_counting", sim_preset="tiny",
                         state_cache=str(shared_cache / "states"), context_frames=0)
             for p in plans]
    results = {}
    for workers in (1, 3):
        BUILT.clear()
        # a long gather window: every running episode joins the batch, whatever the timing
        results[workers] = dict(run_episodes(specs, workers, gather_s=60.0))
        assert len(BUILT) == 1  # loaded once, for every episode
        assert BUILT[0].batches == ([1] * 6 if workers == 1 else [3, 3])  # 2 steps each
    for k in range(len(specs)):
        a, b = results[1][k], results[3][k]
        assert [s.positions_after.tobytes() for s in a.steps] == \
            [s.positions_after.tobytes() for s in b.steps]
