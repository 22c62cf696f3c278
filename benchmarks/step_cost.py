"""Milliseconds per PyBullet step of the default square cloth, lying on the ground or in
the air, under each physics knob that might make a step cheaper.

Why: 86 % of a pick-and-place is `stepSimulation` (benchmarks/profile_split.py), at a step
count fixed by the path, the gripper's speed and dt. This measures the other factor, the
cost of one step, and where it comes from: a cloth in the air steps in a fraction of the
time of one lying on the ground, so the cost is the contacts with the ground, and a knob
that does not touch how those contacts are solved cannot halve it. Run it under
`perf record -g` to see the split inside Bullet (results/README.md, "Where an action's
seconds go").

    PYTHONPATH=. python benchmarks/step_cost.py [--steps 300] [--preset default]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet as p

from harness.sim import config as sim_config
from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.reference_episodes import square

# (label, SimConfig changes, PyBullet engine parameters, cloth lift in metres)
VARIANTS = [
    ("on the ground (the default)", {}, {}, 0.0),
    ("in the air, 0.3 m up (falling)", {}, {}, 0.3),
    ("self-collision off", {"self_collision": False}, {}, 0.0),
    ("face contact off", {"face_contact": False}, {}, 0.0),
    ("cloth friction 0", {"friction": 0.0}, {}, 0.0),
    ("numSolverIterations 1 (50 by default)", {}, {"numSolverIterations": 1}, 0.0),
    ("numSolverIterations 200", {}, {"numSolverIterations": 200}, 0.0),
    ("sparseSdfVoxelSize 0.05", {}, {"sparseSdfVoxelSize": 0.05}, 0.0),
]


def step_ms(config: sim_config.SimConfig, engine: dict, lift: float, steps: int) -> float:
    sim = PyBulletClothSim(config)
    mesh = square(config)
    sim.load_cloth(mesh.with_vertices(mesh.vertices + np.array([0.0, 0.0, lift])))
    if engine:
        sim._call(p.setPhysicsEngineParameter, **engine)
    for _ in range(50):  # let the contacts form (and the falling cloth stay in the air)
        sim._call(p.stepSimulation)
    start = time.perf_counter()
    for _ in range(steps):
        sim._call(p.stepSimulation)
    return 1000 * (time.perf_counter() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--preset", default="default")
    args = parser.parse_args()
    base = sim_config.get_preset(args.preset)
    print(f"{base.vertices_per_side ** 2} vertices, dt {base.timestep:.6f} s, "
          f"{args.steps} steps each")
    print("| variant | ms per step | vs the default |")
    print("|---|---:|---:|")
    reference = None
    for label, changes, engine, lift in VARIANTS:
        # a falling cloth must not reach the ground inside the timing (0.3 m in 0.73 s)
        steps = min(args.steps, 60) if lift else args.steps
        ms = step_ms(base.replace(**changes), engine, lift, steps)
        reference = reference or ms
        print(f"| {label} | {ms:.2f} | {ms / reference:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
