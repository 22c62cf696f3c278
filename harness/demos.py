"""`harness demos`: oracle rollouts of the training split, written as a dataset.

Training episodes use the `train` split only (seen templates; every sub-task choice, the
held-out ones included, as in Deng et al.'s generator; the tasks package guarantees train
and test episodes never coincide). Steps the plan marks as the method's are kept as
demonstrations; the flagged ones (held-out sub-tasks the oracle performs to keep the
sequence going) are dropped, as in Deng's dataset builder. A demonstration counts toward
the episode count even when all of its steps are dropped (docs/protocol.md).

`task="all"` writes one dataset with `episodes` demonstrations of every task, in task then
seed order: Deng and BiFold train one model on all five tasks (`All_{n}.pkl`). A dataset is
cached by its generation parameters, so `harness run` generates it once.

Two processes asking for the same dataset take turns on a lock beside it: the second
waits, then finds and checks the first one's dataset instead of writing it again.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

from tqdm import tqdm

from harness.data import (
    DatasetWriter,
    DemoDataset,
    DemoEpisode,
    DemoStep,
    dataset_path_for,
    software_versions,
)
from harness.episodes import RolloutResult, RolloutSpec, rollout
from harness.locks import exclusive_lock
from harness.paths import writable_directory
from harness.sim.camera import Camera
from harness.sim.config import get_preset
from harness.sim.isolation import isolated_map
from tasks import expand_tasks, get_task
from tasks.plan import EpisodePlan

DEMO_FORMAT = 2  # 2: held-out choices drawn, as Deng's generator; multi-task `all`


@dataclass(frozen=True)
class DemoConfig:
    task: str
    episodes: int = 100
    seed: int = 0
    sim_preset: str = "default"
    camera: Camera = field(default_factory=Camera)
    cache_dir: Path = Path(".cache/fold-harness")
    out: Path | None = None  # default: a directory in the cache, named by the parameters
    workers: int = 1
    progress: bool = True

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ValueError(f"--episodes must be at least 1, got {self.episodes}")
        if self.workers < 1:
            raise ValueError(f"--workers must be at least 1, got {self.workers}")

    def parameters(self) -> dict:
        return {"demo_format": DEMO_FORMAT, "task": self.task,
                "tasks": list(expand_tasks(self.task)), "split": "train",
                "episodes": self.episodes, "seed": self.seed, "sim_preset": self.sim_preset,
                "sim_config": asdict(get_preset(self.sim_preset)),
                "camera": self.camera.to_dict()}


def _episode(plan: EpisodePlan, result: RolloutResult, camera: Camera) -> DemoEpisode | None:
    keep = {s.index for s in plan.steps if s.method_acts}
    by_index = {s.index: s for s in plan.steps}
    steps = tuple(
        DemoStep(instruction=o.instruction, subtask=by_index[o.index].subtask,
                 rgb=o.frame.rgb, depth=o.frame.depth, mask=o.frame.mask,
                 pick_px=o.pick_px, place_px=o.place_px, pick_world=o.pick_world,
                 place_world=o.place_world, positions_before=o.positions_before,
                 positions_after=o.positions_after)
        for o in result.steps if o.index in keep and o.frame is not None)
    if not result.ok or not steps:
        return None
    return DemoEpisode(task=plan.task, subtask=plan.subtask, split=plan.split, seed=plan.seed,
                       cloth=asdict(plan.cloth), camera=camera.to_dict(), steps=steps)


def generate_demos(config: DemoConfig) -> Path:
    """The dataset's path: found in the cache (parameters checked) or generated now."""
    parameters = config.parameters()
    path = config.out or dataset_path_for(config.cache_dir / "datasets", parameters)
    writable_directory(config.cache_dir, "the cache")
    writable_directory(path.parent, "the dataset's directory")
    with exclusive_lock(path.parent / f".{path.name}.lock", f"dataset {path}", wait=True):
        if path.exists():
            # the parameters, then every file's checksum, or a one-line DatasetError
            DemoDataset(path, expected_parameters=parameters).verify_files()
            return path
        _write_demos(config, parameters, path)
    return path


def _write_demos(config: DemoConfig, parameters: dict, path: Path) -> None:
    plans = [get_task(name).plan("train", config.seed + e)
             for name in expand_tasks(config.task) for e in range(config.episodes)]
    specs = [RolloutSpec.oracle(p, config.sim_preset, config.camera,
                                str(config.cache_dir / "states")) for p in plans]
    pending: dict[int, RolloutResult] = {}
    next_index, skipped, untaught = 0, [], 0
    bar = tqdm(total=len(plans), desc=f"demos ({config.task})", unit="ep",
               disable=not config.progress)
    with DatasetWriter(path, parameters, software_versions()) as writer:
        # rollouts finish out of order; episodes are written in seed order (same bytes)
        for k, result in isolated_map(rollout, specs, workers=config.workers):
            pending[k] = result
            bar.update()
            while next_index in pending:
                plan, result = plans[next_index], pending.pop(next_index)
                episode = _episode(plan, result, config.camera)
                if not result.ok:
                    skipped.append(f"{plan.task}/{plan.seed}")
                elif episode is None:
                    untaught += 1
                else:
                    writer.add_episode(episode)
                next_index += 1
    bar.close()
    if untaught:
        print(f"note: {untaught} of {len(plans)} demonstrations drew a held-out sub-task "
              "whose steps are all flagged, so they teach nothing; they count toward "
              "--episodes, as in Deng et al.'s dataset", file=sys.stderr)
    if skipped:
        print(f"warning: {len(skipped)} demo episodes diverged and were left out "
              f"({', '.join(skipped)})", file=sys.stderr)
