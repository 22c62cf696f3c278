"""Do the bimanual plans' labels match the paper's pipeline run on the simulated grasps?

A bimanual plan annotates each step before anything is simulated, from the keypoints'
template points (docs/bimanual.md, "Place labels before simulation"). The paper annotates
from what happened: the vertices each picker held and the start mesh's vertices nearest
their final positions (`tasks.bimanual.annotate_grasps`). This runs the oracle's episodes
and applies the paper's rule to the grasps the simulator recorded (`StepOutcome.arms`),
then prints, per step, whether each arm held the planned keypoint's vertex and whether the
two (pick, place) location pairs agree.

    nice python benchmarks/bimanual_labels.py [--preset tiny] [--seeds 0 1]
"""

from __future__ import annotations

import argparse
import random

from harness.camera import Camera
from harness.protocol.episodes import RolloutSpec, rollout
from harness.sim.config import get_preset
from harness.sim.garments import make_cloth_mesh
from harness.sim.isolation import run_isolated
from tasks import get_task, list_tasks
from tasks.bimanual import annotate_grasps, canonical_coordinates


def check(task: str, split: str, seed: int, preset: str) -> list[tuple[int, bool, bool]]:
    """Per step: (index, every arm held its planned keypoint, the labels agree)."""
    plan = get_task(task).plan(split, seed)
    result = run_isolated(rollout, RolloutSpec.oracle(plan, preset, Camera(), None))
    c = plan.cloth
    mesh = make_cloth_mesh(c.kind, c.width_m, c.height_m, get_preset(preset).vertices_per_side)
    canonical = canonical_coordinates(mesh.vertices, c.width_m, c.height_m)
    rows = []
    for step, outcome in zip(plan.steps, result.steps, strict=False):
        held = {a.arm: a.grasped for a in outcome.arms}
        grasps = {a.arm: (a.grasped, [outcome.positions_after[v] for v in a.grasped])
                  for a in outcome.arms}
        ann = annotate_grasps(c.kind, canonical, outcome.positions_before, grasps.get("left"),
                              grasps.get("right"), random.Random(0))
        pair = ann.pick.location, ann.place.location if ann.place is not None else ""
        same_vertex = all(held.get(arm) == (int(mesh.keypoints[m.pick_keypoint]),)
                          for arm, m in step.arms.items())
        rows.append((step.index, same_vertex, pair == (step.pick_location, step.place_location)))
        if pair != (step.pick_location, step.place_location):
            print(f"  {task} {split} {seed} step {step.index}: simulated {pair}, planned "
                  f"{(step.pick_location, step.place_location)}")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="tiny")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--splits", nargs="+", default=["train", "si", "ut"])
    args = parser.parse_args()
    print("| task | steps | planned vertex held | labels agree |\n|---|---|---|---|")
    for task in list_tasks(suite="bimanual"):
        rows = [r for split in args.splits for seed in args.seeds
                for r in check(task, split, seed, args.preset)]
        print(f"| {task} | {len(rows)} | {sum(r[1] for r in rows)} | {sum(r[2] for r in rows)} |")


if __name__ == "__main__":
    main()
