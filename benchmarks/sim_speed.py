"""Speed and fold quality of the PyBullet cloth backend, per preset.

Prints seconds per pick-and-place (median), simulation steps per second, render ms per
frame at 224 and 384 px, and fold quality (mean distance of the moved vertices to their
mirror targets) for a bimanual half fold, a triangle fold and a corner-to-centre fold.

    .venv/bin/python benchmarks/sim_speed.py [--presets default tiny] [--side 0.3]

`--compare REV` instead times the five tasks' oracle steps under the code of git revision
REV and under this checkout, in one invocation on one machine, the two alternating task
by task, and prints seconds per action and their ratio (benchmarks/speed_probe.py runs in
each; `--set FIELD=VALUE` changes this checkout's side only). `--profile` prints where one
oracle action's seconds go, per task (benchmarks/profile_split.py).

    .venv/bin/python benchmarks/sim_speed.py --compare main [--seeds 0 1] [--set ...]
    .venv/bin/python benchmarks/sim_speed.py --profile [--tasks corner]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from harness.camera import Camera
from harness.sim.config import SimConfig, get_preset, parse_field_override
from harness.sim.garments import make_cloth_mesh
from harness.sim.mesh import ClothMesh
from harness.sim.protocol import GripperMove, PickPlaceParams
from harness.sim.pybullet_backend import PyBulletClothSim

Fold = Callable[[ClothMesh], tuple[list[GripperMove], np.ndarray, np.ndarray]]


def _kp(mesh: ClothMesh, name: str) -> np.ndarray:
    return mesh.vertices[mesh.keypoints[mesh.keypoint_names.index(name)]]


def half_fold(mesh: ClothMesh):
    """Bottom edge onto the top edge with two grippers; moved = the bottom half."""
    v = mesh.vertices
    moves = [GripperMove(tuple(_kp(mesh, "bottom_left")), tuple(_kp(mesh, "top_left"))),
             GripperMove(tuple(_kp(mesh, "bottom_right")), tuple(_kp(mesh, "top_right")))]
    cy = v[:, 1].mean()
    moved = np.flatnonzero(v[:, 1] < cy - 1e-9)
    target = v[moved].copy()
    target[:, 1] = 2 * cy - target[:, 1]
    return moves, moved, target


def triangle_fold(mesh: ClothMesh):
    """Bottom-right corner onto the top-left one; moved = below the anti-diagonal."""
    v = mesh.vertices
    a, b = _kp(mesh, "bottom_right"), _kp(mesh, "top_left")
    moves = [GripperMove(tuple(a), tuple(b))]
    c = v.mean(axis=0)
    n = (a - b)[:2] / np.linalg.norm((a - b)[:2])  # fold line normal, towards the grasp
    s = (v[:, :2] - c[:2]) @ n
    moved = np.flatnonzero(s > 1e-9)
    target = v[moved].copy()
    target[:, :2] -= 2 * s[moved, None] * n
    return moves, moved, target


def corner_fold(mesh: ClothMesh):
    """Bottom-right corner to the centre; moved = the corner triangle that folds over."""
    v = mesh.vertices
    a, c = _kp(mesh, "bottom_right"), _kp(mesh, "center")
    moves = [GripperMove(tuple(a), tuple(c))]
    mid = (a + c)[:2] / 2
    n = (a - c)[:2] / np.linalg.norm((a - c)[:2])
    s = (v[:, :2] - mid) @ n
    moved = np.flatnonzero(s > 1e-9)
    target = v[moved].copy()
    target[:, :2] -= 2 * s[moved, None] * n
    return moves, moved, target


FOLDS: dict[str, Fold] = {"half": half_fold, "triangle": triangle_fold, "corner": corner_fold}


def run_fold(config: SimConfig, fold: Fold, side: float, lift_height: float = 0.1
             ) -> tuple[float, float, int, dict]:
    """(seconds for the action, mean error of moved vertices, steps, report info)."""
    mesh = make_cloth_mesh("square", side, side, config.vertices_per_side)
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh)
        sim.settle()
        flat = sim.positions()
        moves, moved, target = fold(mesh.with_vertices(flat))
        t0 = time.perf_counter()
        report = sim.pick_and_place(moves, PickPlaceParams(lift_height=lift_height,
                                                           speed=config.gripper_speed))
        seconds = time.perf_counter() - t0
        x = sim.positions()
    err = float(np.linalg.norm(x[moved, :2] - target[:, :2], axis=1).mean())
    steps = report.move_steps + report.settle_steps
    return seconds, err, steps, {"settled": report.settled, "move": report.move_steps,
                                 "settle": report.settle_steps,
                                 "grasped": [len(g) for g in report.grasped_vertices]}


def render_ms(config: SimConfig, size: int, side: float, repeats: int = 10) -> float:
    mesh = make_cloth_mesh("square", side, side, config.vertices_per_side)
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh)
        cam = Camera(width=size, height=size)
        sim.render(cam)
        t0 = time.perf_counter()
        for _ in range(repeats):
            sim.render(cam)
        return (time.perf_counter() - t0) / repeats * 1000


TASKS = ("corner", "triangle", "half", "tshirt", "trousers")
ROOT = Path(__file__).resolve().parents[1]


def probe(checkout: Path, task: str, seeds: list[int], preset: str,
          changes: list[str]) -> dict:
    """One task's oracle-step timings under the code in `checkout` (a fresh process)."""
    command = [sys.executable, str(ROOT / "benchmarks" / "speed_probe.py"), "--tasks", task,
               "--preset", preset, "--seeds", *map(str, seeds)]
    if changes:
        command += ["--set", *changes]
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    done = subprocess.run(command, cwd=checkout, env=env, check=True, capture_output=True,
                          text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])[task]


def compare(rev: str, tasks: list[str], seeds: list[int], preset: str,
            changes: list[str]) -> None:
    """The oracle steps' seconds per action at `rev` and here, alternating per task."""
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q",
                        str(old), rev], check=True)
        try:
            head = subprocess.run(["git", "-C", str(old), "rev-parse", "--short", "HEAD"],
                                  check=True, capture_output=True, text=True).stdout.strip()
            print(f"seconds per oracle pick-and-place, preset {preset}, seeds {seeds}: "
                  f"{rev} ({head}) against this checkout"
                  + (f" with {' '.join(changes)}" if changes else ""))
            print("| task | actions | old s/action | new s/action | old steps | new steps "
                  "| ratio old/new |\n|---|---|---|---|---|---|---|")
            ratios = []
            for task in tasks:
                before = probe(old, task, seeds, preset, [])
                after = probe(ROOT, task, seeds, preset, changes)
                a = statistics.fmean(before["seconds"])
                b = statistics.fmean(after["seconds"])
                ratios.append(a / b)
                flag = "" if not (before["diverged"] or after["diverged"]) else (
                    f" (diverged: {before['diverged']} old, {after['diverged']} new)")
                print(f"| {task} | {len(after['seconds'])} | {a:.2f} | {b:.2f} | "
                      f"{statistics.fmean(before['steps']):.0f} | "
                      f"{statistics.fmean(after['steps']):.0f} | {a / b:.2f}x{flag} |")
            print(f"smallest ratio {min(ratios):.2f}x, geometric mean "
                  f"{statistics.geometric_mean(ratios):.2f}x")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(old)], check=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=["default", "tiny"])
    parser.add_argument("--side", type=float, default=0.3, help="square cloth side, metres")
    parser.add_argument("--repeats", type=int, default=3, help="runs per fold (median)")
    parser.add_argument("--compare", metavar="REV", default=None)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE")
    args = parser.parse_args()
    for change in args.set:
        parse_field_override(change)  # a bad one stops here, in one line
    if args.compare:
        compare(args.compare, args.tasks, args.seeds, args.presets[0], args.set)
        return
    if args.profile:
        from profile_split import action  # this script's folder is on sys.path

        for task in args.tasks:
            action(task, args.presets[0])
        return
    for name in args.presets:
        cfg = get_preset(name)
        n = make_cloth_mesh("square", args.side, args.side, cfg.vertices_per_side).num_vertices
        print(f"== preset {name}: {n} vertices, dt {cfg.timestep:.5f}, side {args.side} m")
        times, rates = [], []
        for fold_name, fold in FOLDS.items():
            errs = []
            for _ in range(args.repeats):
                sec, err, steps, info = run_fold(cfg, fold, args.side)
                times.append(sec)
                rates.append(steps / sec)
                errs.append(err)
            print(f"  {fold_name:8s} fold error {100 * statistics.median(errs):.2f} cm "
                  f"(runs: {', '.join(f'{100 * e:.2f}' for e in errs)}), "
                  f"{sec:.2f} s, {info}")
        print(f"  seconds per pick-and-place: median {statistics.median(times):.2f} "
              f"(min {min(times):.2f}, max {max(times):.2f})")
        print(f"  simulation steps per second: {statistics.median(rates):.0f}")
        for size in (224, 384):
            print(f"  render {size}x{size}: {render_ms(cfg, size, args.side):.1f} ms/frame")


if __name__ == "__main__":
    main()
