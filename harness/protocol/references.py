"""The oracle reference rollouts, cached on disk and shared by every method.

The success metric compares a method's cloth after each step with the oracle's cloth
after the same step of the same episode. That reference depends only on the plan, the
simulator preset and the camera (the oracle acts through pixels like everyone), so it is
computed once per episode and kept as a small npz keyed by those parameters and by the
revisions of the code that computes it (harness/protocol/revisions.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.protocol.episodes import RolloutResult, RolloutSpec
from harness.protocol.revisions import generator_revision_fields
from harness.sim.config import get_preset
from harness.util.atomic_files import atomic_write
from harness.util.cache_files import BadEntry, read_npz_entry
from harness.util.jsonvalues import parameters_digest

REFERENCE_FORMAT = 2  # 2: the cloth mask after each step (mask IoU)


@dataclass(frozen=True)
class Reference:
    positions_after: np.ndarray  # (S, N, 3): the oracle's cloth after each step
    depth_after: np.ndarray  # (S, H, W) float32: subgoal frames for goal-conditioned methods
    mask_after: np.ndarray | None = None  # (S, H, W) bool: the oracle's cloth mask
    diverged: str | None = None


def reference_key(spec: RolloutSpec) -> str:
    """The plan, the physics and the camera, and the revisions of the code that rolls them
    out (the simulator's inside `SimConfig.key()`; harness/protocol/revisions.py)."""
    payload = {
        "format": REFERENCE_FORMAT,
        "plan": spec.plan.to_dict(),
        "sim": get_preset(spec.sim_preset).key(),
        "camera": spec.camera.to_dict(),
        **generator_revision_fields(),
    }
    return parameters_digest(payload)[:20]


def reference_path(cache_root: Path, spec: RolloutSpec) -> Path:
    plan = spec.plan
    name = f"{plan.split}-{plan.seed}-{reference_key(spec)}.npz"
    return cache_root / "references" / plan.task / name


def reference_spec(spec: RolloutSpec) -> RolloutSpec:
    """The spec of the all-oracle reference rollout of the same episode."""
    return RolloutSpec.oracle(spec.plan, spec.sim_preset, spec.camera, spec.state_cache)


def reference_from_rollout(result: RolloutResult) -> Reference:
    n = len(result.initial_positions)
    positions = (np.stack([s.positions_after for s in result.steps]) if result.steps
                 else np.zeros((0, n, 3)))
    # the frame a step acted on shows the cloth after the previous step
    frames = [s.frame for s in result.steps[1:]]
    if result.final_frame is not None:
        frames.append(result.final_frame)
    depth = (np.stack([f.depth for f in frames]).astype(np.float32) if frames
             else np.zeros((0, 1, 1), np.float32))
    masks = (np.stack([s.mask_after for s in result.steps]).astype(bool) if result.steps
             else np.zeros((0, 1, 1), bool))
    return Reference(positions_after=positions, depth_after=depth, mask_after=masks,
                     diverged=result.diverged)


def _read_reference(data: np.lib.npyio.NpzFile) -> Reference:
    positions, depth = data["positions_after"], data["depth_after"]
    masks = data["mask_after"]
    diverged = str(data["diverged"]) or None
    if (positions.ndim != 3 or positions.shape[-1] != 3 or depth.ndim != 3
            or masks.ndim != 3 or len(masks) != len(positions)
            or not np.isfinite(positions).all()):
        raise BadEntry(f"arrays of shape {positions.shape}, {depth.shape} and {masks.shape}")
    return Reference(positions, depth, masks.astype(bool), diverged)


def load_reference(path: Path) -> Reference | None:
    """The cached reference at `path`; None when missing or damaged (then recomputed)."""
    return read_npz_entry(path, _read_reference)


def save_reference(path: Path, reference: Reference) -> None:
    with atomic_write(path) as handle:
        np.savez_compressed(handle, positions_after=reference.positions_after,
                            depth_after=reference.depth_after,
                            mask_after=reference.mask_after,
                            diverged=np.array(reference.diverged or ""))
