"""The success metric of Deng et al. as BiFold evaluates it.

After each pick-and-place, error = mean Euclidean distance between corresponding cloth
vertices of the method's state and the oracle's state after the same step; the action
succeeds when the error is below the threshold (0.0125 m: two SoftGym particle radii).
See docs in README ("What success means here") for its calibration on this simulator.
"""

from __future__ import annotations

import numpy as np

SUCCESS_THRESHOLD_M = 0.0125


def mean_vertex_distance(positions: np.ndarray, reference: np.ndarray) -> float:
    if positions.shape != reference.shape:
        raise ValueError(f"vertex arrays differ in shape: {positions.shape} vs {reference.shape}")
    return float(np.linalg.norm(positions - reference, axis=-1).mean())


def summarise_split(records: list[dict]) -> dict:
    """success_rate / mean_error_m over the method's steps of these episode records."""
    steps = [s for r in records for s in r["steps"] if s["method_acts"]]
    # a step lost to a diverged simulation counts as a failure and has no error value
    errors = [s["error_m"] for s in steps if s["error_m"] is not None]
    successes = [bool(s["success"]) for s in steps]
    return {
        "episodes": len(records),
        "steps": len(steps),
        "success_rate": float(np.mean(successes)) if successes else 0.0,
        "mean_error_m": float(np.mean(errors)) if errors else None,  # JSON has no NaN
        "diverged_episodes": sum(1 for r in records if r["status"] == "diverged"),
        "reference_diverged_episodes": sum(
            1 for r in records if r["status"] == "reference_diverged"),
    }
