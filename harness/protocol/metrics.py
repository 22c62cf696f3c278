"""The success metric of Deng et al. as BiFold evaluates it, and the three rates we report.

After each pick-and-place, error = mean Euclidean distance between corresponding cloth
vertices of the method's state and the oracle's state after the same step; the step
succeeds when the error is below the threshold (0.0125 m: two SoftGym particle radii).
BiFold's evaluator also records the IoU of the cloth mask with the oracle's mask after
each step. See docs/protocol.md ("Success") and the README's metric section.

Bimanual tasks (docs/bimanual.md) are scored as the paper's Table III scores its bimanual
simulation: the same per-step error and mask IoU against the oracle's step, and a step
succeeds when its IoU is at least 0.8 (`IOU_SUCCESS_THRESHOLD`, "Success_{IoU >= 80}"); the
error is reported, not thresholded (`step_success`).

Three rates per split, because the paper's number mixes the method's steps with the
oracle's (docs/protocol.md):

* `success_rate`: every scored step of every episode, oracle-performed steps included: the
  definition behind Table I;
* `method_step_success_rate`: only the steps the method performs;
* `episode_success_rate`: the fraction of episodes in which every method step succeeds.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

SUCCESS_THRESHOLD_M = 0.0125
RATES: tuple[str, ...] = ("success_rate", "method_step_success_rate", "episode_success_rate")
DEFAULT_RATE = "success_rate"  # the paper's definition: every step, oracle steps included
#: Table III's bimanual success: the step's cloth mask overlaps the oracle's by IoU >= 0.8.
IOU_SUCCESS_THRESHOLD = 0.8
#: How a step is judged: Deng's vertex error (Table I) or Table III's mask IoU.
SUCCESS_RULES: tuple[str, ...] = ("error", "iou")


def success_rule(step: object) -> str:
    """"iou" for a bimanual step (a `tasks.plan.BimanualStepPlan`), "error" otherwise."""
    return "iou" if hasattr(step, "arms") else "error"


def step_success(rule: str, error: float | None, iou: float | None, threshold_m: float) -> bool:
    """Whether a step succeeded under `rule`; a step with no value (lost) fails."""
    if rule == "iou":
        return iou is not None and iou >= IOU_SUCCESS_THRESHOLD
    if rule == "error":
        return error is not None and error < threshold_m
    raise ValueError(f"unknown success rule {rule!r}; valid: {', '.join(SUCCESS_RULES)}")


def mean_vertex_distance(positions: np.ndarray, reference: np.ndarray) -> float:
    if positions.shape != reference.shape:
        raise ValueError(f"vertex arrays differ in shape: {positions.shape} vs {reference.shape}")
    return float(np.linalg.norm(positions - reference, axis=-1).mean())


def mask_iou(mask: np.ndarray, reference: np.ndarray) -> float:
    """Intersection over union of two cloth masks (two empty masks agree: 1.0)."""
    if mask.shape != reference.shape:
        raise ValueError(f"masks differ in shape: {mask.shape} vs {reference.shape}")
    union = np.logical_or(mask, reference).sum()
    if union == 0:
        return 1.0
    return float(np.logical_and(mask, reference).sum() / union)


def _mean(values: Iterable[float | bool]) -> float | None:
    """The mean, or None where there is nothing to average (JSON has no NaN)."""
    values = [float(v) for v in values]
    return float(np.mean(values)) if values else None


def summarise_split(records: list[dict]) -> dict:
    """The rates, errors and counts of one split's episode records.

    An episode whose oracle reference diverged has no steps and is not scored. A step lost
    to a diverged simulation counts as a failure and has no error or IoU value.
    """
    scored = [r for r in records if r["status"] != "reference_diverged"]
    steps = [s for r in scored for s in r["steps"]]
    method = [s for s in steps if s["method_acts"]]
    episodes_ok = [all(s["success"] for s in r["steps"] if s["method_acts"]) for r in scored]
    return {
        "episodes": len(records),
        "scored_episodes": len(scored),
        "steps": len(steps),
        "method_steps": len(method),
        "success_rate": _mean(s["success"] for s in steps),
        "method_step_success_rate": _mean(s["success"] for s in method),
        "episode_success_rate": _mean(episodes_ok),
        "mean_error_m": _mean(s["error_m"] for s in steps if s["error_m"] is not None),
        "method_step_mean_error_m": _mean(
            s["error_m"] for s in method if s["error_m"] is not None),
        "mask_iou": _mean(s["mask_iou"] for s in steps if s.get("mask_iou") is not None),
        "diverged_episodes": sum(1 for r in records if r["status"] == "diverged"),
        "reference_diverged_episodes": len(records) - len(scored),
    }
