"""One rollout of one episode plan: the loop that joins a task, the simulator and a policy.

A rollout is a pure function of its `RolloutSpec` (plan, method, checkpoint, simulator
preset, camera), run in a fresh process by the callers (`harness.sim.isolation`), because
a PyBullet process that has already simulated one episode does not reproduce the next one
bit for bit. The oracle reference of an episode is the same function with method "oracle".
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass, field

import numpy as np

from harness.action_checks import check_action
from harness.actions import action_to_moves
from harness.methods.base import Method, Policy
from harness.methods.oracle import OraclePolicy
from harness.methods.registry import get_method
from harness.sim.camera import Camera
from harness.sim.config import get_preset
from harness.sim.errors import SimulationDiverged
from harness.sim.protocol import ClothSim, PickPlaceParams, RenderedFrame
from harness.types import Keyframe, Observation, Privileged
from tasks.plan import EpisodePlan, StepPlan

CONTEXT_FRAMES = 3  # BiFold's H: previous keyframes given to every method


@dataclass(frozen=True)
class RolloutSpec:
    """Everything a fresh process needs to replay an episode (picklable)."""

    plan: EpisodePlan
    method: str = "oracle"
    checkpoint: str | None = None
    method_config: dict = field(default_factory=dict)
    sim_preset: str = "default"
    camera: Camera = field(default_factory=Camera)
    state_cache: str | None = None  # directory of cached settled initial states
    keep_frames: bool = False  # keep each step's observation images (demos, pictures)
    subgoals: tuple[np.ndarray, ...] = ()  # reference depth after each step (goal methods)


@dataclass
class StepOutcome:
    index: int
    actor: str  # "method" or "oracle"
    instruction: str
    pick_px: tuple[float, float] | None  # None when the action was refused
    place_px: tuple[float, float] | None
    pick_world: tuple[float, float, float] | None
    place_world: tuple[float, float, float] | None
    grasped: int  # vertices held by the gripper
    positions_before: np.ndarray
    positions_after: np.ndarray
    frame: RenderedFrame | None = None  # the observation this step acted on
    mask_after: np.ndarray | None = None  # the cloth mask after the step (mask IoU)
    failure: str | None = None  # why the method's action was refused (action_checks)
    failure_detail: str | None = None


@dataclass(frozen=True)
class MethodError:
    """An exception the method raised (building, resetting or acting), as plain text."""

    type: str
    message: str
    traceback: str
    step_index: int | None  # None: before the first step (build / load / reset)

    @classmethod
    def current(cls, exc: BaseException, step_index: int | None) -> MethodError:
        return cls(type(exc).__name__, " ".join(str(exc).split()), traceback.format_exc(),
                   step_index)


@dataclass
class RolloutResult:
    initial_positions: np.ndarray
    steps: list[StepOutcome]
    final_frame: RenderedFrame | None = None
    diverged: str | None = None  # the divergence message, when the simulation blew up
    diverged_at_step: int | None = None
    method_error: MethodError | None = None  # the episode stopped at the method's exception

    @property
    def ok(self) -> bool:
        return self.diverged is None and self.method_error is None


def _make_policy(method: Method, spec: RolloutSpec) -> Policy:
    if spec.checkpoint is not None:
        return method.load(spec.checkpoint, seed=spec.plan.seed)
    return method.build(spec.method_config, seed=spec.plan.seed)


def _observation(frame: RenderedFrame, camera: Camera, step: StepPlan, plan: EpisodePlan,
                 context: list[Keyframe], subgoals: tuple[np.ndarray, ...],
                 keypoints: np.ndarray | None) -> Observation:
    return Observation(
        rgb=frame.rgb, depth=frame.depth, mask=frame.mask, camera=camera,
        instruction=step.instruction, task=plan.task, step_index=step.index,
        context=tuple(context[-CONTEXT_FRAMES:]), subgoals=subgoals,
        privileged=None if keypoints is None else Privileged(keypoints, step),
    )


def _params(step: StepPlan, sim_speed: float) -> PickPlaceParams:
    return PickPlaceParams(lift_height=step.lift_height_m, speed=sim_speed * step.speed_scale)


def rollout(spec: RolloutSpec) -> RolloutResult:
    """Run the plan: the method acts where `method_acts`, the oracle elsewhere."""
    from harness.sim.initial_states import initial_cloth
    from harness.sim.pybullet_backend import PyBulletClothSim

    config = get_preset(spec.sim_preset)
    mesh = initial_cloth(spec.plan.cloth, config, spec.state_cache)
    method = get_method(spec.method)
    oracle = OraclePolicy()
    sim: ClothSim = PyBulletClothSim(config)
    try:
        sim.load_cloth(mesh, appearance_seed=spec.plan.cloth.appearance_seed)
        result = RolloutResult(initial_positions=sim.positions(), steps=[])
        try:
            policy = _make_policy(method, spec)
            policy.reset()
        except Exception as exc:  # the method's bug: recorded, and the run goes on
            result.method_error = MethodError.current(exc, None)
            return result
        context: list[Keyframe] = []
        frame = sim.render(spec.camera)  # after each step, the next one's observation
        for step in spec.plan.steps:
            before = sim.positions()
            keypoints = mesh.keypoint_positions(before)
            by_method = step.method_acts
            actor = policy if by_method else oracle
            sees_truth = (not by_method) or method.privileged
            obs = _observation(frame, spec.camera, step, spec.plan, context, spec.subgoals,
                               keypoints if sees_truth else None)
            try:
                action = actor.act(obs)
            except Exception as exc:
                if not by_method:
                    raise  # the oracle's exception is the harness's bug
                result.method_error = MethodError.current(exc, step.index)
                return result
            refusal = check_action(action, spec.camera) if by_method else None
            if refusal is not None:  # never executed: the cloth stays as it is
                result.steps.append(StepOutcome(
                    index=step.index, actor="method", instruction=step.instruction,
                    pick_px=None, place_px=None, pick_world=None, place_world=None, grasped=0,
                    positions_before=before, positions_after=before.copy(),
                    frame=frame if spec.keep_frames else None, mask_after=frame.mask,
                    failure=refusal.failure, failure_detail=refusal.detail))
                context.append(Keyframe(frame.rgb, frame.depth, frame.mask, step.instruction))
                continue
            moves = action_to_moves(action, spec.camera, frame.depth)
            arm = next(iter(action.arms().values()))
            try:
                report = sim.pick_and_place(moves, _params(step, config.gripper_speed))
                after = sim.positions()
            except SimulationDiverged as err:
                result.diverged, result.diverged_at_step = str(err), step.index
                return result
            acted_on, frame = frame, sim.render(spec.camera)
            result.steps.append(StepOutcome(
                index=step.index, actor="method" if by_method else "oracle",
                instruction=step.instruction, pick_px=arm.pick, place_px=arm.place,
                pick_world=moves[0].pick, place_world=moves[0].place,
                grasped=int(sum(len(g) for g in report.grasped_vertices)),
                positions_before=before, positions_after=after,
                frame=acted_on if spec.keep_frames else None, mask_after=frame.mask,
            ))
            context.append(Keyframe(acted_on.rgb, acted_on.depth, acted_on.mask,
                                    step.instruction))
        if spec.keep_frames:
            result.final_frame = frame
        return result
    finally:
        sim.close()
