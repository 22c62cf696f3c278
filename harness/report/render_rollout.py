"""`harness render`: one episode of any method beside its oracle reference, as a picture.

Why a module of its own: a picture needs three things the evaluation also computes, and
takes them from the same code so that the picture shows what `harness eval` scores:

* the oracle reference of the episode (`harness.protocol.references.reference_from_rollout`), run
  here with its frames because the cached reference keeps no actions, and the oracle's
  pick and place of every step are drawn;
* the method's rollout (`harness.protocol.episodes`), with the reference's subgoals and the
  method's context frames, as in `harness.evaluation`;
* per step the error and success (`harness.evaluation.score_episode`).

Heatmaps come only through the optional `Policy.last_heatmaps` hook: the harness never
imports a method's internals. Drawing is `harness.report.pictures`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from harness.camera import Camera
from harness.evaluation import score_episode
from harness.methods.base import Method, Policy, declared_subgoals
from harness.methods.registry import get_method
from harness.protocol.episodes import (
    RolloutResult,
    RolloutSpec,
    StepOutcome,
    make_policy,
    rollout,
)
from harness.protocol.metrics import IOU_SUCCESS_THRESHOLD, SUCCESS_THRESHOLD_M
from harness.protocol.references import reference_from_rollout
from harness.report.pictures import (
    Arrow,
    EpisodePicture,
    StepPicture,
    save_picture,
    validate_format,
)
from harness.sim.config import get_preset
from harness.sim.isolation import run_isolated
from harness.types import Observation
from tasks import get_task
from tasks.plan import EpisodePlan

HEATMAP_KEYS = ("pick", "place")
Heatmaps = dict[str, np.ndarray]


@dataclass(frozen=True)
class RenderRequest:
    """One `harness render`: the episode, the method and where the picture goes."""

    task: str
    split: str
    seed: int
    out: Path
    method: str = "oracle"
    checkpoint: str | None = None
    method_config: dict = field(default_factory=dict)
    sim_preset: str = "default"
    size: int = 224
    cache_dir: Path = Path(".cache/fold-harness")
    fmt: str = "png"
    heatmaps: bool = False
    threshold_m: float = SUCCESS_THRESHOLD_M


@dataclass
class Rendered:
    path: Path
    picture: EpisodePicture
    result: RolloutResult  # the method's rollout
    reference: RolloutResult  # the oracle's


def rollout_with_heatmaps(spec: RolloutSpec) -> tuple[RolloutResult, dict[int, Any]]:
    """`harness.protocol.episodes.rollout`, asking the policy for `last_heatmaps()` after
    each of its actions through rollout's `after_act`: the same loop and policy, so the
    same episode. A function of its own so that it runs, maps included, in a fresh process;
    the maps come back raw (step index -> the hook's value) and are checked by the caller.
    """
    heatmaps: dict[int, Any] = {}

    def keep(policy: Policy, obs: Observation) -> None:
        heatmaps[obs.step_index] = policy.last_heatmaps()

    return rollout(spec, after_act=keep), heatmaps


def has_heatmap_hook(policy: Policy) -> bool:
    return type(policy).last_heatmaps is not Policy.last_heatmaps


def checked_heatmaps(method: str, value: Any) -> Heatmaps | None:
    """The hook's value as two finite 2-D float arrays; ValueError (one line) otherwise."""
    if value is None:
        return None
    expected = "expected None or {'pick': HxW array, 'place': HxW array}"
    if not isinstance(value, dict) or set(value) != set(HEATMAP_KEYS):
        keys = sorted(value) if isinstance(value, dict) else type(value).__name__
        raise ValueError(f"method {method!r}: last_heatmaps() returned {keys}; {expected}")
    maps = {}
    for key in HEATMAP_KEYS:
        array = np.asarray(value[key], dtype=np.float32)
        if array.ndim != 2 or min(array.shape) < 1 or not np.isfinite(array).all():
            raise ValueError(f"method {method!r}: last_heatmaps()[{key!r}] has shape "
                             f"{array.shape} or non-finite values; {expected}")
        maps[key] = array
    return maps


def _require_hook(method: Method, name: str, spec: RolloutSpec) -> None:
    """Refuse --heatmaps before any simulation when the method's policy has no hook."""
    policy = make_policy(method, spec.checkpoint, spec.method_config, spec.plan.seed)
    if not has_heatmap_hook(policy):
        raise ValueError(f"method {name!r} gives no heatmaps (its policy "
                         f"{type(policy).__name__} does not implement "
                         "Policy.last_heatmaps); drop --heatmaps")


def _arrow(step: StepOutcome | None) -> Arrow | None:
    if step is None or step.pick_px is None or step.place_px is None:
        return None
    return Arrow(tuple(step.pick_px), tuple(step.place_px))


def _second_arrow(step: StepOutcome | None) -> Arrow | None:
    """The second acting arm's pick -> place (a two-arm step of a bimanual task)."""
    if step is None or len(step.arms) < 2:
        return None
    return Arrow(tuple(step.arms[1].pick_px), tuple(step.arms[1].place_px))


def episode_picture(plan: EpisodePlan, result: RolloutResult, reference: RolloutResult,
                    record: dict, heatmaps: dict[int, Heatmaps | None],
                    threshold_m: float = SUCCESS_THRESHOLD_M) -> EpisodePicture:
    """The panels' contents: each executed (or refused) step, then the result."""
    done = {s.index: s for s in result.steps}
    oracle = {s.index: s for s in reference.steps}
    scores = {s["index"]: s for s in record["steps"]}
    steps = []
    for number, step in enumerate(plan.steps, start=1):
        outcome = done.get(step.index)
        if outcome is None or outcome.frame is None:  # never reached
            continue
        score = scores.get(step.index)
        steps.append(StepPicture(
            number=number, actor=outcome.actor, instruction=step.instruction,
            rgb=outcome.frame.rgb, acted=_arrow(outcome), reference=_arrow(oracle.get(step.index)),
            error_m=None if score is None else score["error_m"],
            success=None if score is None else bool(score["success"]),
            note=outcome.failure, heatmaps=heatmaps.get(step.index),
            acted_second=_second_arrow(outcome),
            reference_second=_second_arrow(oracle.get(step.index)),
            mask_iou=None if score is None or score.get("success_rule") != "iou"
            else score["mask_iou"]))
    return EpisodePicture(steps=steps, final_rgb=None if result.final_frame is None
                          else result.final_frame.rgb,
                          final_caption=_final_caption(result, record, threshold_m))


def _final_caption(result: RolloutResult, record: dict, threshold_m: float) -> str:
    if result.method_error is not None:
        return f"stopped: the method raised {result.method_error.type}"
    if result.diverged is not None:
        return "stopped: the simulation diverged"
    if record["status"] == "reference_diverged":
        return "not scored: the oracle reference diverged"
    scored = record["steps"]
    good = sum(bool(s["success"]) for s in scored)
    if scored and all(s.get("success_rule") == "iou" for s in scored):
        return (f"{good} of {len(scored)} steps succeeded "
                f"(mask IoU >= {IOU_SUCCESS_THRESHOLD:.1f})")
    return f"{good} of {len(scored)} steps succeeded (error < {1000 * threshold_m:.1f} mm)"


def render_episode(request: RenderRequest) -> Rendered:
    """Run the reference and the method's episode (each in a fresh process), score every
    step and write the picture. Bad names are refused (ValueError) before any simulation."""
    validate_format(request.fmt)
    plan = get_task(request.task).plan(request.split, request.seed)
    method = get_method(request.method)
    get_preset(request.sim_preset)
    if request.size < 16:
        raise ValueError(f"--size {request.size} is too small; give at least 16 pixels")
    camera = Camera(width=request.size, height=request.size)
    state_cache = str(request.cache_dir / "states")
    spec = RolloutSpec(plan=plan, method=request.method, checkpoint=request.checkpoint,
                       method_config=request.method_config, sim_preset=request.sim_preset,
                       camera=camera, state_cache=state_cache, keep_frames=True,
                       context_frames=method.context_frames)
    if request.heatmaps:
        _require_hook(method, request.method, spec)
    reference_spec = RolloutSpec.oracle(plan, request.sim_preset, camera, state_cache)
    reference_run = run_isolated(rollout, reference_spec)
    reference = reference_from_rollout(reference_run)
    raw: dict[int, Any] = {}
    if request.method == "oracle" and not request.method_config and not request.checkpoint \
            and not request.heatmaps:
        result = reference_run  # the oracle's episode is its reference
    else:
        spec = replace(spec, subgoals=declared_subgoals(method, reference.depth_after))
        if request.heatmaps:
            result, raw = run_isolated(rollout_with_heatmaps, spec)
        else:
            result = run_isolated(rollout, spec)
    heatmaps = {index: checked_heatmaps(request.method, value) for index, value in raw.items()}
    record = score_episode(plan, 0, result, reference, request.threshold_m)
    picture = episode_picture(plan, result, reference_run, record, heatmaps,
                              request.threshold_m)
    path = save_picture(picture, request.out, request.fmt)
    return Rendered(path=path, picture=picture, result=result, reference=reference_run)
