"""Actions the protocol refuses: recorded as failed method steps naming the reason, never
executed."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from harness.camera import Camera
from harness.protocol.action_checks import check_action
from harness.types import Action, PixelPickPlace

CAMERA = Camera(width=224, height=224)
GOOD = PixelPickPlace((100.0, 120.0), (30.5, 200.0))


@pytest.mark.parametrize(("action", "failure"), [
    (Action(right=GOOD), None),
    (Action(left=GOOD), None),
    (Action.single((0.0, 0.0), (223.99, 223.99)), None),
    (Action(left=GOOD, right=GOOD), "second_arm"),
    (Action(), "no_arm"),
    (Action.single((-0.5, 10.0), (10.0, 10.0)), "off_image"),
    (Action.single((10.0, 10.0), (10.0, 224.0)), "off_image"),
    (Action.single((float("nan"), 10.0), (10.0, 10.0)), "non_finite"),
    (Action.single((10.0, 10.0), (float("inf"), 10.0)), "non_finite"),
    (Action(right=PixelPickPlace(("a", "b"), (1.0, 1.0))), "not_an_action"),
    ({"pick": (1.0, 1.0), "place": (2.0, 2.0)}, "not_an_action"),
    (None, "not_an_action"),
])
def test_check_action(action, failure):
    refusal = check_action(action, CAMERA)
    assert (refusal and refusal.failure) == failure
    if refusal is not None:
        assert "\n" not in refusal.detail


def test_refused_actions_fail_their_steps_and_the_episode_goes_on(tmp_path, shared_cache,
                                                                  plugin_env):
    """On the real simulator: each bad action is one failed step with its reason; the
    cloth is not touched (nothing grasped) and the oracle's later step still runs."""
    modes = ["second_arm", "off_image", "non_finite", "not_an_action"]
    out = tmp_path / "refused"
    run = subprocess.run(
        [sys.executable, "-m", "harness.cli", "eval", "--method", "misbehaving",
         "--method-config", json.dumps({"modes": modes}), "--task", "corner", "--split", "si",
         "--episodes", "2", "--preset", "tiny", "--out", str(out), "--cache",
         str(shared_cache), "--no-progress", "--workers", "2"],
        capture_output=True, text=True, env=plugin_env)
    assert run.returncode == 0, run.stderr
    records = sorted((json.loads(line) for line in (out / "records.jsonl").open()),
                     key=lambda r: r["episode"])
    # episode seed e starts at modes[e]; corner si: the method acts at 3 of the 4 steps
    assert [[s.get("failure") for s in r["steps"] if s["method_acts"]] for r in records] == [
        ["second_arm", "off_image", "non_finite"], ["off_image", "non_finite", "not_an_action"]]
    for record in records:
        assert record["status"] == "ok"
        refused = [s for s in record["steps"] if s["method_acts"]]
        assert all(s["success"] is False and s["grasped_vertices"] == 0
                   and s["error_m"] is not None and s["failure_detail"] for s in refused)
        (oracle,) = [s for s in record["steps"] if not s["method_acts"]]
        assert oracle["grasped_vertices"] > 0 and oracle["error_m"] is not None
        assert all(s["repaired_steps"] == 0 for s in refused)  # never executed
        assert isinstance(oracle["repaired_steps"], int)  # the step guard's count
    stats = json.loads((out / "summary.json").read_text())["splits"]["si"]
    assert {k: stats[k] for k in ("episodes", "steps", "method_steps",
                                  "method_step_success_rate", "episode_success_rate",
                                  "refused_steps", "method_error_episodes",
                                  "diverged_episodes")} == {
        "episodes": 2, "steps": 8, "method_steps": 6, "method_step_success_rate": 0.0,
        "episode_success_rate": 0.0, "refused_steps": 6, "method_error_episodes": 0,
        "diverged_episodes": 0}
    # the paper's rate counts the two oracle steps, whatever they scored on the cloth left
    oracle_passed = sum(s["success"] for r in records for s in r["steps"] if not s["method_acts"])
    assert stats["success_rate"] == oracle_passed / 8
