"""How often the simulator diverges under the `random` policy: the floor of every learner.

A diverged episode counts against the method, so an unstable simulator takes points from
any imperfect policy. This script rolls out method "random" (uniform pick on the cloth
mask, uniform place in the image) over N si episodes per task, each in a fresh process,
and prints per task the episodes run, how many diverged, the causes, how many physics
steps the contact-glitch guard repaired (docs/simulator.md), and the fastest vertex speed
the guard let through as physical (in clean and in diverged episodes: the margin that
`SimConfig.glitch_throw_speed` is chosen from). Target: 0 diverged.

    nice python benchmarks/random_divergence.py [--episodes 50] [--preset default]
        [--tasks corner half ...] [--workers 2] [--first-seed 0] [--seeds 2 40]
        [--set glitch_throw_speed=24 ...]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

from harness.protocol.episodes import RolloutResult, RolloutSpec, rollout
from harness.sim import config as sim_config
from harness.sim import pybullet_backend
from harness.sim.isolation import isolated_map
from tasks import get_task, list_tasks


def _outcome(spec: RolloutSpec, overrides: dict[str, float | bool]
             ) -> tuple[str | None, int | None, int, float]:
    """(divergence message or None, step index, repaired physics steps, fastest kept
    vertex speed in m/s) of one random rollout; runs isolated, so the preset changed by
    `overrides` and the wrapped pick_and_place live only in this episode's process."""
    preset = sim_config.get_preset(spec.sim_preset)
    sim_config.PRESETS[spec.sim_preset] = preset.replace(**overrides)
    fastest = [0.0]
    original = pybullet_backend.PyBulletClothSim.pick_and_place

    def recording(sim, moves, params):  # the wrapped method's own arguments
        try:
            return original(sim, moves, params)
        finally:
            fastest[0] = max(fastest[0], sim.fastest_kept_speed)

    pybullet_backend.PyBulletClothSim.pick_and_place = recording
    result: RolloutResult = rollout(spec)
    return (result.diverged, result.diverged_at_step,
            sum(step.repaired_steps for step in result.steps), fastest[0])


def _outcome_of(job: tuple[RolloutSpec, dict[str, float | bool]]
                ) -> tuple[str | None, int | None, int, float]:
    """`_outcome` of one (spec, overrides) pair: isolated_map passes one argument."""
    return _outcome(*job)


def _speeds(values: list[float]) -> str:
    """'max / median' of fastest-kept speeds in m/s ('-' for none)."""
    if not values:
        return "-"
    ordered = sorted(values)
    return f"{ordered[-1]:.1f} / {ordered[len(ordered) // 2]:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="si episodes per task")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--preset", default="default")
    parser.add_argument("--tasks", nargs="+", default=list_tasks())
    parser.add_argument("--seeds", type=int, nargs="+",
                        help="these seeds instead of --first-seed/--episodes")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="FIELD=VALUE",
                        help="change a field of the preset (repeatable)")
    args = parser.parse_args()
    seeds = args.seeds or list(range(args.first_seed, args.first_seed + args.episodes))
    try:
        overrides = dict(sim_config.parse_field_override(o) for o in args.overrides)
        sim_config.get_preset(args.preset).replace(**overrides)  # a bad value fails here, once
    except ValueError as err:
        parser.error(str(err))
    changed = "".join(f", {k}={v}" for k, v in overrides.items())
    print(f"random policy, si split, preset {args.preset}{changed}, {len(seeds)} episodes per "
          f"task (seeds {seeds[0]}..{seeds[-1]})", flush=True)
    rows = []
    for name in args.tasks:
        task = get_task(name)
        specs = [(RolloutSpec(plan=task.plan("si", seed), method="random",
                              sim_preset=args.preset), overrides) for seed in seeds]
        t0 = time.perf_counter()
        causes: Counter[str] = Counter()
        repaired = 0
        clean_speeds: list[float] = []
        diverged_speeds: list[float] = []
        for i, (message, step, repairs, fastest) in isolated_map(
                _outcome_of, specs, workers=args.workers):
            repaired += repairs
            if message is None:
                clean_speeds.append(fastest)
            else:
                diverged_speeds.append(fastest)
                cause = message.split("(", 1)[1].split(")", 1)[0] if "(" in message else message
                causes[cause] += 1
                print(f"  {name} seed {seeds[i]} step {step}: {message} (fastest kept "
                      f"vertex {fastest:.1f} m/s)", flush=True)
        seconds = time.perf_counter() - t0
        rows.append((name, len(specs), sum(causes.values()), causes, repaired,
                     _speeds(clean_speeds), _speeds(diverged_speeds), seconds))
        print(f"  {name}: {sum(causes.values())} of {len(specs)} diverged "
              f"({seconds:.0f} s)", flush=True)
    print("\n| task | episodes | diverged | causes | repaired steps | fastest kept m/s, clean "
          "(max / median) | fastest kept m/s, diverged | seconds |")
    print("|---|---:|---:|---|---:|---:|---:|---:|")
    for name, n, bad, causes, repaired, clean, diverged, seconds in rows:
        text = ", ".join(f"{c} {k}" for c, k in sorted(causes.items())) or "-"
        print(f"| {name} | {n} | {bad} | {text} | {repaired} | {clean} | {diverged} | "
              f"{seconds:.0f} |")
    total = sum(r[2] for r in rows)
    print(f"\ntotal: {total} of {sum(r[1] for r in rows)} episodes diverged")


if __name__ == "__main__":
    main()
