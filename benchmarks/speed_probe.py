"""Seconds per pick-and-place of each task's oracle steps, printed as one JSON line: the
probe that benchmarks/sim_speed.py `--compare` runs in each of two checkouts.

It reads only what every revision of the harness has (tasks, the oracle rollout and the
backend's `pick_and_place`), so the same file measures an older checkout too:

    PYTHONPATH=CHECKOUT python benchmarks/speed_probe.py --tasks corner half \\
        [--seeds 0] [--preset default] [--set FIELD=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--preset", default="default")
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE")
    args = parser.parse_args()

    from harness.camera import Camera
    from harness.protocol.episodes import RolloutSpec, rollout
    from harness.sim import config as sim_config
    from harness.sim.pybullet_backend import PyBulletClothSim
    from tasks import get_task

    if args.set:
        changes = dict(sim_config.parse_field_override(s) for s in args.set)
        sim_config.PRESETS[args.preset] = sim_config.PRESETS[args.preset].replace(**changes)
    seconds: list[float] = []
    steps: list[int] = []
    inner = PyBulletClothSim.pick_and_place

    def timed(self, moves, params):
        start = time.perf_counter()
        report = inner(self, moves, params)
        seconds.append(time.perf_counter() - start)
        steps.append(report.move_steps + report.settle_steps)
        return report

    PyBulletClothSim.pick_and_place = timed  # type: ignore[method-assign]
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        for task in args.tasks:
            for seed in args.seeds:
                spec = RolloutSpec.oracle(get_task(task).plan("si", seed), args.preset,
                                          Camera(), cache)
                rollout(spec)  # the initial state, settled and cached outside the timing
                seconds.clear()
                steps.clear()
                result = rollout(spec)
                row = out.setdefault(task, {"seconds": [], "steps": [], "diverged": 0})
                row["seconds"] += seconds
                row["steps"] += steps
                row["diverged"] += int(result.diverged is not None)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
