"""Where the seconds go: one oracle pick-and-place, one `harness eval` episode, one
demonstration, each split into its parts.

    PYTHONPATH=. python benchmarks/profile_split.py action [--task corner] [--preset default]
    PYTHONPATH=. python benchmarks/profile_split.py eval [--task corner] [--method oracle]
    PYTHONPATH=. python benchmarks/profile_split.py demo [--task corner]

`action` runs the task's first oracle step (seed 0) in this process under cProfile and
splits its seconds: PyBullet's `stepSimulation`, the step guard's Python (harness/sim/
pybullet_backend.py `_step`), mesh reads and writes, the gripper's path, the grasp and
anchors, settling, then one observation's render and its trip through a pipe (what an
episode server sends its parent each method step).

`eval` and `demo` run the real commands from a fresh cache, with the harness's child
processes profiled too (harness/util/profiling.py), and split them: server start, initial
state, oracle references, the method's act(), physics, render, inter-process traffic,
records. Profiling slows Python-heavy parts more than the C-heavy physics; the shares are
what to read, and `harness eval`'s timings.json holds the unprofiled seconds.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pickle
import pstats
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from multiprocessing import Pipe
from pathlib import Path

from harness.util.profiling import PROFILE_ENV

# (file suffix or "~" for built-ins, function name substring)
Key = tuple[str, str]


class Profile:
    """Summed pstats of one or more .prof files (or a live profile)."""

    def __init__(self, stats: pstats.Stats) -> None:
        self.raw = stats.stats  # type: ignore[attr-defined]
        self.total = stats.total_tt  # type: ignore[attr-defined]

    def _rows(self, key: Key):
        where, name = key
        for (file, _line, func), row in self.raw.items():
            if name in func and (file.endswith(where) or (where == "~" and file == "~")):
                yield row

    def own(self, key: Key) -> float:
        """Seconds inside the matching functions themselves (tottime)."""
        return sum(row[2] for row in self._rows(key))

    def cumulative(self, key: Key) -> float:
        """Seconds in the matching functions and all they call (cumtime)."""
        return sum(row[3] for row in self._rows(key))


def load(paths: list[Path]) -> Profile | None:
    if not paths:
        return None
    stats = pstats.Stats(str(paths[0]))
    for path in paths[1:]:
        stats.add(str(path))
    return Profile(stats)


STEP = ("~", "stepSimulation")
READ = ("~", "getMeshData")
WRITE = ("~", "resetMeshData")
GUARD = ("pybullet_backend.py", "_step")
SETTLE = ("pybullet_backend.py", "_settle")
GRASP = ("pybullet_backend.py", "_grasp")
ANCHOR = ("~", "createSoftBodyAnchor")
RENDER = ("pybullet_backend.py", "render")
PICK_PLACE = ("pybullet_backend.py", "pick_and_place")


def sim_split(prof: Profile) -> list[tuple[str, float]]:
    """The simulator's parts of a profile: physics, guard, mesh I/O, grasp, settling."""
    physics, reads, writes = prof.own(STEP), prof.own(READ), prof.own(WRITE)
    guard = prof.cumulative(GUARD) - physics - reads - writes
    moving = prof.cumulative(PICK_PLACE) - prof.cumulative(SETTLE)
    return [("physics steps (stepSimulation)", physics),
            ("step guard (Python in _step)", max(0.0, guard)),
            ("mesh reads (getMeshData)", reads),
            ("mesh writes (resetMeshData)", writes),
            ("grasp and anchors", prof.cumulative(GRASP) + prof.own(ANCHOR)),
            ("of the action: moving", moving),
            ("of the action: settling", prof.cumulative(SETTLE))]


def print_split(title: str, total: float, rows: list[tuple[str, float]]) -> None:
    print(f"{title}: {total:.2f} s")
    for name, seconds in rows:
        share = f"{100 * seconds / total:5.1f} %" if total > 0 else ""
        print(f"  {name:<44}{seconds:8.2f} s  {share}")


def action(task: str, preset: str) -> None:
    """The oracle rollout of `task`'s seed 0 in this process, split per action."""
    from harness.camera import Camera
    from harness.protocol.episodes import RolloutSpec, rollout
    from harness.sim.config import get_preset
    from harness.sim.garments import make_cloth_mesh
    from harness.sim.pybullet_backend import PyBulletClothSim
    from tasks import get_task

    plan = get_task(task).plan("si", 0)
    camera = Camera()
    with tempfile.TemporaryDirectory() as cache:
        spec = RolloutSpec.oracle(plan, preset, camera, cache)
        rollout(spec)  # settles and caches the initial state outside the profile
        profile = cProfile.Profile()
        start = time.perf_counter()
        profile.enable()
        result = rollout(spec)
        profile.disable()
        wall = time.perf_counter() - start
    prof = Profile(pstats.Stats(profile))
    actions = len(result.steps)
    per_action = prof.cumulative(PICK_PLACE) / max(1, actions)
    config = get_preset(preset)
    vertices = make_cloth_mesh("square", 0.3, 0.3, config.vertices_per_side).num_vertices
    print(f"== the {task} oracle episode (seed 0), preset {preset}: {actions} actions, "
          f"{wall:.2f} s in all; square cloths of this preset have {vertices} vertices")
    print_split("one action (the mean of the episode's)", per_action,
                [(name, seconds / max(1, actions)) for name, seconds in sim_split(prof)])
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(make_cloth_mesh("square", 0.3, 0.3, config.vertices_per_side))
        frame = sim.render(camera)
        render_s = _timed(lambda: sim.render(camera))
    print(f"one observation: render {1000 * render_s:.1f} ms; through a pipe "
          f"{1000 * _pipe_seconds(frame):.1f} ms ({len(pickle.dumps(frame)) / 1e6:.2f} MB)")


def _timed(fn: Callable[[], object], repeats: int = 5) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


def _pipe_seconds(obj: object, repeats: int = 5) -> float:
    """One send and receive of `obj` through a multiprocessing pipe, as the servers do (the
    receiving end in a thread: a pipe holds less than one frame)."""
    a, b = Pipe()
    pool = ThreadPoolExecutor(1)

    def trip() -> None:
        received = pool.submit(b.recv)
        a.send(obj)
        received.result()

    try:
        return _timed(trip, repeats)
    finally:
        pool.shutdown()


def profiled_command(argv: list[str], directory: Path) -> tuple[float, Profile, Profile | None,
                                                              Profile | None]:
    """Run `harness ARGV` in this process (profiled) with its children profiled into
    `directory`: (wall seconds, parent, episode servers, isolated rollouts)."""
    from harness.cli import main

    os.environ[PROFILE_ENV] = str(directory)
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    try:
        main(argv)
    finally:
        profile.disable()
        del os.environ[PROFILE_ENV]
    wall = time.perf_counter() - start
    servers = load(sorted(directory.glob("server-*.prof")))
    rollouts = load(sorted(directory.glob("rollout-*.prof")))
    return wall, Profile(pstats.Stats(profile)), servers, rollouts


def child_split(prof: Profile | None) -> list[tuple[str, float]]:
    if prof is None:
        return []
    return [("initial state (cached or settled)", prof.cumulative(("initial_states.py",
                                                                   "initial_cloth"))),
            ("cloth load", prof.cumulative(("pybullet_backend.py", "load_cloth"))),
            ("render", prof.cumulative(RENDER)),
            *sim_split(prof)[:5],
            ("pipe sends (observations, results)", prof.cumulative(("connection.py",
                                                                   "send")))]


def eval_split(task: str, method: str, episodes: int, preset: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        argv = ["eval", "--method", method, "--task", task, "--preset", preset,
                "--episodes", str(episodes), "--split", "si", "--workers", "1",
                "--out", str(root / "out"), "--cache", str(root / "cache"), "--no-progress"]
        wall, parent, servers, rollouts = profiled_command(argv, root / "profiles")
    print(f"== harness {' '.join(argv[:9])} (fresh cache, workers 1)")
    print_split("the command (wall)", wall, [
        ("oracle references (incl. their servers)",
         parent.cumulative(("evaluation.py", "_references"))),
        ("server start (processes)", parent.cumulative(("isolation.py", "start_process"))),
        ("the method's act() (this process)",
         parent.cumulative(("episode_servers.py", "answer_"))),
        ("records and summary", parent.cumulative(("records.py", "append_json_line"))
         + parent.cumulative(("evaluation.py", "_summary"))),
    ])
    print_split("inside the reference rollouts (CPU)", rollouts.total if rollouts else 0.0,
                child_split(rollouts))
    print_split("inside the episode servers (CPU)", servers.total if servers else 0.0,
                [*child_split(servers),
                 ("the oracle's act() (privileged, in the server)",
                  servers.cumulative(("oracle.py", "act")) if servers else 0.0)])


def demo_split(task: str, episodes: int, preset: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        argv = ["demos", "--task", task, "--preset", preset, "--episodes", str(episodes),
                "--workers", "1", "--cache", str(root / "cache"), "--no-progress"]
        wall, parent, _, rollouts = profiled_command(argv, root / "profiles")
    print(f"== harness {' '.join(argv[:7])} (fresh cache, workers 1)")
    print_split("the command (wall)", wall, [
        ("process start", parent.cumulative(("isolation.py", "start_process"))),
        ("dataset writes", parent.cumulative(("writer.py", "add_episode"))),
    ])
    print_split("inside the rollouts (CPU)", rollouts.total if rollouts else 0.0,
                child_split(rollouts))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("action", "eval", "demo"))
    parser.add_argument("--task", default="corner")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--method", default="oracle")
    parser.add_argument("--episodes", type=int, default=1)
    args = parser.parse_args()
    if args.what == "action":
        action(args.task, args.preset)
    elif args.what == "eval":
        eval_split(args.task, args.method, args.episodes, args.preset)
    else:
        demo_split(args.task, args.episodes, args.preset)


if __name__ == "__main__":
    main()
