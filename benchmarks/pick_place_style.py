"""Fold quality of the gripper styles ("deng", "arc") on the oracle steps of all five tasks.

Runs the oracle's plan of each task (pick = kp[pick], place = pick + gamma * (kp[place] -
pick), keypoints re-read every step, as harness/methods/oracle.py) with each
`SimConfig.pick_place_style`, every episode in a fresh process, and prints a Markdown table
per task and style:

- target: the picked keypoint's horizontal distance to its place target after the step
  (mean over steps); T-shirt hem and trousers leg-over-leg steps also on rows of their own;
- drag: mean horizontal displacement, during the step, of the vertices on the far side of
  the fold line (the perpendicular bisector of pick and place), which should stay put;
- s/action: wall seconds per pick-and-place;
- slipped: oracle steps whose grasp slipped (should be 0: slipping is for wild drags);
- sens 5 / sens 10: mean vertex error (over steps) between the oracle and an oracle whose
  pick (and place) is displaced 5 / 10 mm in a seeded random direction: the lower, the less
  chaotic the metric is under a near-perfect action.

    nice python benchmarks/pick_place_style.py [--preset default] [--seeds 0 1 2]
        [--vertices 17] [--tasks ...] [--workers 2]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from harness.sim.config import PICK_PLACE_STYLES, SimConfig, get_preset, parse_field_override
from harness.sim.isolation import isolated_map
from harness.sim.protocol import GripperMove, PickPlaceParams
from tasks import get_task, list_tasks
from tasks.plan import EpisodePlan

OFFSETS_M = (0.0, 0.005, 0.01)


@dataclass(frozen=True)
class Job:
    plan: EpisodePlan
    config: SimConfig
    offset_m: float


@dataclass
class EpisodeOutcome:
    after: list[np.ndarray]  # positions after each step
    target: list[float]  # picked keypoint to its place target, per step (metres)
    drag: list[float]  # far side of the fold line, per step (metres)
    kinds: list[str]  # "hem", "leg" or "other", per step
    seconds: list[float]
    diverged: str | None = None
    slipped: int = 0  # steps whose grasp slipped (SimConfig.slip_stretch)


def _kind(task: str, primitive: str) -> str:
    if primitive != "multi":
        return "other"
    return {"tshirt": "hem", "trousers": "leg"}.get(task, "other")


def oracle_episode(job: Job) -> EpisodeOutcome:
    """The oracle's plan on `job.config` (runs in a fresh process); a failure is recorded,
    so one bad episode does not lose the others."""
    try:
        return _oracle_episode(job)
    except Exception as exc:  # reported in the table's last column
        return EpisodeOutcome([], [], [], [], [], diverged=f"error: {exc!r}")


def _oracle_episode(job: Job) -> EpisodeOutcome:
    from harness.sim.errors import SimulationDiverged
    from harness.sim.initial_states import initial_cloth
    from harness.sim.pybullet_backend import PyBulletClothSim

    plan, config = job.plan, job.config
    mesh = initial_cloth(plan.cloth, config, None)
    rng = np.random.default_rng(plan.seed)  # as OraclePolicy: one direction per step
    out = EpisodeOutcome([], [], [], [], [])
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh, appearance_seed=plan.cloth.appearance_seed)
        for step in plan.steps:
            before = sim.positions()
            kp = mesh.keypoint_positions(before)
            pick = kp[step.pick_keypoint]
            place = pick + step.gamma * (kp[step.place_keypoint] - pick)
            if job.offset_m > 0.0:
                angle = rng.uniform(0.0, 2.0 * np.pi)
                shift = job.offset_m * np.array([np.cos(angle), np.sin(angle), 0.0])
                pick, place = pick + shift, place + shift
            params = PickPlaceParams(lift_height=step.lift_height_m,
                                     speed=config.gripper_speed * step.speed_scale)
            t0 = time.perf_counter()
            try:
                report = sim.pick_and_place([GripperMove(tuple(pick), tuple(place))], params)
                after = sim.positions()
                out.slipped += report.slipped
            except SimulationDiverged as err:
                out.diverged = str(err)
                return out
            out.seconds.append(time.perf_counter() - t0)
            vertex = mesh.keypoints[step.pick_keypoint]
            out.target.append(float(np.linalg.norm(after[vertex, :2] - place[:2])))
            normal = (pick - place)[:2] / max(float(np.linalg.norm((pick - place)[:2])), 1e-9)
            side = (before[:, :2] - 0.5 * (pick + place)[:2]) @ normal
            stay = side < -0.01  # a centimetre clear of the fold line, on the place side
            moved = np.linalg.norm((after - before)[stay, :2], axis=1)
            out.drag.append(float(moved.mean()) if stay.any() else float("nan"))
            out.kinds.append(_kind(plan.task, step.primitive))
            out.after.append(after)
    return out


def _fmt(values: list[float]) -> str:
    v = [x for x in values if np.isfinite(x)]
    return f"{100 * float(np.mean(v)):.2f}" if v else "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="default")
    parser.add_argument("--vertices", type=int, default=None,
                        help="vertices along the longer side (default: the preset's)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--tasks", nargs="+", default=list_tasks())
    parser.add_argument("--styles", nargs="+", default=list(PICK_PLACE_STYLES))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-sensitivity", action="store_true",
                        help="skip the displaced-pick runs (the sens columns)")
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE",
                        help="SimConfig overrides, e.g. release_hold_seconds=0.2")
    args = parser.parse_args()
    base = get_preset(args.preset)
    try:
        base = base.replace(**dict(parse_field_override(item) for item in args.set))
    except ValueError as err:
        parser.error(str(err))
    if args.vertices is not None:
        base = base.replace(vertices_per_side=args.vertices)
    jobs = [Job(get_task(t).plan("si", seed), base.replace(pick_place_style=style), off)
            for t in args.tasks for style in args.styles for seed in args.seeds
            for off in (OFFSETS_M[:1] if args.no_sensitivity else OFFSETS_M)]
    results: dict[tuple[str, str, int, float], EpisodeOutcome] = {}
    for i, outcome in isolated_map(oracle_episode, jobs, workers=args.workers):
        job = jobs[i]
        results[(job.plan.task, job.config.pick_place_style, job.plan.seed, job.offset_m)] = outcome
        if outcome.diverged:
            print(f"{job.plan.task} seed {job.plan.seed} {job.config.pick_place_style} offset "
                  f"{job.offset_m}: {outcome.diverged}", flush=True)
    print(f"preset {args.preset}, {base.vertices_per_side} vertices on the long side, "
          f"si seeds {args.seeds}, overrides {args.set or 'none'}; distances in cm\n")
    print("| task | style | steps | target | hem/leg target | drag | s/action "
          "| sens 5 mm | sens 10 mm | slipped | failed |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for task in args.tasks:
        for style in args.styles:
            target, special, drag, secs, diverged, slipped = [], [], [], [], 0, 0
            sens: dict[float, list[float]] = {off: [] for off in OFFSETS_M[1:]}
            for seed in args.seeds:
                ref = results[(task, style, seed, 0.0)]
                diverged += ref.diverged is not None
                slipped += ref.slipped
                target += ref.target
                special += [t for t, k in zip(ref.target, ref.kinds, strict=True) if k != "other"]
                drag += ref.drag
                secs += ref.seconds
                for off in sens:
                    other = results.get((task, style, seed, off))
                    if other is None:
                        continue
                    diverged += other.diverged is not None
                    sens[off] += [float(np.linalg.norm(a - b, axis=1).mean())
                                  for a, b in zip(ref.after, other.after, strict=False)]
            steps = len(target)
            print(f"| {task} | {style} | {steps} | {_fmt(target)} | {_fmt(special)} | "
                  f"{_fmt(drag)} | {np.mean(secs) if secs else float('nan'):.2f} | "
                  f"{_fmt(sens[0.005])} | {_fmt(sens[0.01])} | {slipped} | {diverged} |")


if __name__ == "__main__":
    main()
