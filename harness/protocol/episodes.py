"""One rollout of one episode plan: the loop that joins a task, the simulator and a policy.

A rollout is a pure function of its `RolloutSpec` (plan, method, checkpoint, simulator
preset, camera), run in a fresh process (`harness.sim.isolation`), because a PyBullet
process that has already simulated one episode does not reproduce the next one bit for
bit. The oracle reference of an episode is the same function with method "oracle".

Two ways to run it, with the same loop and so the same bits:

* `rollout(spec)`: everything in one process, the method's policy built there too;
* `serve_episode(conn, spec)`: an episode server (`harness.executors.episode_servers`). The server
  owns the simulator and performs the oracle's steps itself, so privileged data never
  leaves it; for each method step it sends the observation to the parent, where the policy
  lives (loaded once, acting on many episodes at once), and executes the action it gets
  back.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from harness.camera import Camera
from harness.methods.base import Method, Policy
from harness.methods.oracle import OraclePolicy
from harness.methods.registry import get_method
from harness.protocol.action_checks import Refusal, check_action, task_max_arms
from harness.protocol.actions import action_to_moves
from harness.protocol.observations import observation_at
from harness.sim.config import get_preset
from harness.sim.errors import SimulationDiverged
from harness.sim.protocol import ClothSim, PickPlaceParams, RenderedFrame
from harness.types import Action, Keyframe, Observation, Privileged
from tasks.plan import EpisodePlan, StepPlan

DEFAULT_CONTEXT_FRAMES = Method.context_frames  # a method sets its own (BiFold: H = 3)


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
    context_frames: int = DEFAULT_CONTEXT_FRAMES  # previous keyframes in each observation

    @classmethod
    def oracle(cls, plan: EpisodePlan, sim_preset: str, camera: Camera,
               state_cache: str | None) -> RolloutSpec:
        """The all-oracle rollout of `plan` with its frames: references and demonstrations."""
        return cls(plan=plan, method="oracle", sim_preset=sim_preset, camera=camera,
                   state_cache=state_cache, keep_frames=True)


@dataclass(frozen=True)
class ArmOutcome:
    """What one arm did in a step: its pixels and the world points they were lifted to."""

    arm: str  # "left" or "right" (harness.types.ARMS)
    pick_px: tuple[float, float]
    place_px: tuple[float, float]
    pick_world: tuple[float, float, float]
    place_world: tuple[float, float, float]
    grasped: tuple[int, ...] = ()  # the mesh vertices this arm's gripper held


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
    # physics steps repaired as self-collision glitches (harness/sim/pybullet_backend.py)
    repaired_steps: int = 0
    # every acting arm, in ARMS order; `pick_px` ... `place_world` above are the first one's
    # (a unimanual step's only arm), kept as they were for the readers of one arm
    arms: tuple[ArmOutcome, ...] = ()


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
    # measured by the episode servers' parent (harness/protocol/timings.py): wall seconds of the
    # episode, and the seconds of each act it answered (per observation of a batch)
    episode_seconds: float | None = None
    act_seconds: list[float] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.diverged is None and self.method_error is None


def make_policy(method: Method, checkpoint: str | Path | None, config: Mapping[str, Any],
                seed: int) -> Policy:
    """The one way a method's policy is made: loaded from its checkpoint, else built from
    its config. An episode (`rollout`), the episode servers' shared and per-episode policies
    (harness/executors/episode_servers.py), the check before a run (harness/evaluation.py)
    and the pictures (harness/report/render_rollout.py) all make theirs here, so each gets
    the policy the others would."""
    if checkpoint is not None:
        if Path(checkpoint).is_file():
            return load_weights_file(method, checkpoint, config, seed)
        return method.load(checkpoint, seed=seed)
    return method.build(dict(config), seed=seed)


def takes_weights_file(method: Method) -> bool:
    """A learned method that converts weights saved by its official code
    (baselines/common/learned.py `LearnedMethod.load_official`)."""
    converts = getattr(method, "converts_official_weights", None)
    return callable(getattr(method, "load_official", None)) and bool(
        converts is None or converts())


def load_weights_file(method: Method, path: str | Path, config: Mapping[str, Any],
                      seed: int) -> Policy:
    """A policy from a state_dict file of the method's official code, in the architecture
    `config` builds (the `paper` preset unless the run said otherwise)."""
    if not takes_weights_file(method):
        raise ValueError(f"method {method.name!r} loads a checkpoint directory, not the file "
                         f"{path}; give the directory `harness train --method {method.name}` "
                         "wrote")
    return method.load_official(path, dict(config), seed=seed)


def _params(step: StepPlan, sim_speed: float) -> PickPlaceParams:
    return PickPlaceParams(lift_height=step.lift_height_m, speed=sim_speed * step.speed_scale)


#: What acting on a method step gives: an action to execute, a refusal, or the method's error.
Reply = Action | Refusal | MethodError


#: Called after each of the policy's actions with the policy and the observation it acted
#: on (the heatmaps of harness/report/render_rollout.py); what it raises is the method's.
AfterAct = Callable[[Policy, Observation], None]


def rollout(spec: RolloutSpec, after_act: AfterAct | None = None) -> RolloutResult:
    """Run the plan in this process: the method acts where `method_acts`, the oracle
    elsewhere; the method's policy is built (or loaded) here, for this episode.

    `after_act` watches the policy without changing the episode: the record is the same
    with or without it, unless it raises (then that step is the method's error)."""
    method = get_method(spec.method)
    try:
        policy = make_policy(method, spec.checkpoint, spec.method_config, spec.plan.seed)
        policy.reset()
    except Exception as exc:  # the method's bug: recorded, and the run goes on
        return RolloutResult(initial_positions=np.zeros((0, 3)), steps=[],
                             method_error=MethodError.current(exc, None))

    def act(obs: Observation) -> Reply:
        try:
            action = policy.act(obs)
            if after_act is not None:
                after_act(policy, obs)
        except Exception as exc:
            return MethodError.current(exc, obs.step_index)
        return check_action(action, spec.camera, task_max_arms(spec.plan.task)) or action

    return run_episode(spec, act, privileged=method.privileged)


def serve_episode(conn: Connection, spec: RolloutSpec, policy_here: bool) -> None:
    """An episode server's life: run `spec`, asking the parent for each method step's
    action (`("act", observation)` out, a `Reply` back), and send `("done", result)`.

    `policy_here` (privileged methods, the oracle) builds the method's policy in the
    server instead, as `rollout` does: privileged observations never leave this process.
    """
    if policy_here:
        conn.send(("done", rollout(spec)))
        return

    def ask_parent(obs: Observation) -> Reply:
        conn.send(("act", obs))
        return conn.recv()

    conn.send(("done", run_episode(spec, ask_parent, privileged=False)))


def run_episode(spec: RolloutSpec, act_for_method: Callable[[Observation], Reply],
                privileged: bool) -> RolloutResult:
    """The one episode loop: oracle steps here, method steps through `act_for_method`.

    `privileged` gives the method's observations the simulator's keypoints (only the
    oracle's kind of method may read them).
    """
    from harness.sim.initial_states import initial_cloth
    from harness.sim.pybullet_backend import PyBulletClothSim

    config = get_preset(spec.sim_preset)
    mesh = initial_cloth(spec.plan.cloth, config, spec.state_cache)
    oracle = OraclePolicy()
    sim: ClothSim = PyBulletClothSim(config)
    try:
        sim.load_cloth(mesh, appearance_seed=spec.plan.cloth.appearance_seed)
        result = RolloutResult(initial_positions=sim.positions(), steps=[])
        history: list[Keyframe] = []
        frame = sim.render(spec.camera)  # after each step, the next one's observation
        for step in spec.plan.steps:
            before = sim.positions()
            keypoints = mesh.keypoint_positions(before)
            by_method = step.method_acts
            sees_truth = (not by_method) or privileged
            obs = observation_at(Keyframe(frame.rgb, frame.depth, frame.mask, step.instruction),
                                 spec.camera, spec.plan.task, step.index, spec.plan.seed,
                                 history, spec.context_frames, spec.subgoals,
                                 Privileged(keypoints, step) if sees_truth else None)
            reply: Reply = act_for_method(obs) if by_method else oracle.act(obs)
            if isinstance(reply, MethodError):
                result.method_error = reply
                return result
            if isinstance(reply, Refusal):  # never executed: the cloth stays as it is
                result.steps.append(StepOutcome(
                    index=step.index, actor="method", instruction=step.instruction,
                    pick_px=None, place_px=None, pick_world=None, place_world=None, grasped=0,
                    positions_before=before, positions_after=before.copy(),
                    frame=frame if spec.keep_frames else None, mask_after=frame.mask,
                    failure=reply.failure, failure_detail=reply.detail))
                history.append(Keyframe(frame.rgb, frame.depth, frame.mask, step.instruction))
                continue
            action = reply
            moves = action_to_moves(action, spec.camera, frame.depth)
            acting = action.arms()  # in ARMS order, as `moves`
            arm = next(iter(acting.values()))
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
                repaired_steps=report.repaired_steps,
                arms=tuple(ArmOutcome(name, pp.pick, pp.place, move.pick, move.place,
                                      tuple(int(v) for v in held))
                           for (name, pp), move, held in zip(acting.items(), moves,
                                                             report.grasped_vertices,
                                                             strict=True)),
            ))
            history.append(Keyframe(acted_on.rgb, acted_on.depth, acted_on.mask,
                                    step.instruction))
        if spec.keep_frames:
            result.final_frame = frame
        return result
    finally:
        sim.close()
