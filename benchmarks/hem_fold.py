"""The T-shirt hem fold per gripper style, one arm twice (Table I) and two arms at once.

Deng et al.'s T-shirt task folds the hem up as two single-arm actions (6 -> 0, then
7 -> 1, gamma 1.1); the protocol's "multi" steps stay two sequential one-arm steps. The
two-arm variant is shown for comparison only, never as Table I. This script folds a flat
0.40 m T-shirt each way with each `pick_place_style` on the real simulator and prints the
mean distance of the lower half to its mirror image across the fold line, and how far the
upper half (which should stay put) was dragged. Run:

    python benchmarks/hem_fold.py [--preset default] [--arc-ratio 0.5]
"""

from __future__ import annotations

import argparse

import numpy as np

from harness.sim.config import PICK_PLACE_STYLES, get_preset
from harness.sim.garments import make_cloth_mesh
from harness.sim.isolation import run_isolated
from harness.sim.protocol import GripperMove, PickPlaceParams

GAMMA = 1.1
LIFT_M = 0.125


def hem_fold(preset: str, style: str, arc_ratio: float, simultaneous: bool
             ) -> tuple[float, float]:
    """(lower half to mirror targets, upper half drift), metres, in a fresh process."""
    from harness.sim.pybullet_backend import PyBulletClothSim

    config = get_preset(preset).replace(pick_place_style=style, min_arc_height_ratio=arc_ratio)
    mesh = make_cloth_mesh("tshirt", 0.40, 0.34, config.vertices_per_side)
    params = PickPlaceParams(lift_height=LIFT_M, speed=config.gripper_speed)

    def move(x: np.ndarray, pick: int, place: int) -> GripperMove:
        p = x[mesh.keypoints[pick]]
        return GripperMove(tuple(p), tuple(p + GAMMA * (x[mesh.keypoints[place]] - p)))

    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh)
        sim.settle()
        start = sim.positions()
        if simultaneous:
            sim.pick_and_place([move(start, 6, 0), move(start, 7, 1)], params)
        else:
            sim.pick_and_place([move(sim.positions(), 6, 0)], params)
            sim.pick_and_place([move(sim.positions(), 7, 1)], params)
        end = sim.positions()
    fold_y = 0.5 * (start[mesh.keypoints[6], 1] + start[mesh.keypoints[0], 1])
    lower = start[:, 1] < fold_y
    mirrored = start.copy()
    mirrored[:, 1] = 2 * fold_y - start[:, 1]
    to_target = np.linalg.norm((end - mirrored)[lower][:, :2], axis=1).mean()
    drift = np.linalg.norm((end - start)[~lower][:, :2], axis=1).mean()
    return float(to_target), float(drift)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="default")
    parser.add_argument("--arc-ratio", type=float,
                        default=get_preset("default").min_arc_height_ratio)
    args = parser.parse_args()
    print(f"preset {args.preset}, arc ratio {args.arc_ratio} (arc style only), gamma {GAMMA}, "
          f"lift {LIFT_M} m")
    for style in PICK_PLACE_STYLES:
        for simultaneous in (False, True):
            to_target, drift = run_isolated(hem_fold, args.preset, style, args.arc_ratio,
                                            simultaneous)
            name = "two arms at once (variant)" if simultaneous else "one arm, twice (Table I)"
            print(f"  {style:4s} {name:26s} lower half to mirror targets "
                  f"{100 * to_target:.2f} cm, upper half dragged {100 * drift:.2f} cm")


if __name__ == "__main__":
    main()
