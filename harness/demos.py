"""`harness demos`: oracle rollouts of the training split, written as a dataset.

Training episodes use the `train` split only (seen sub-tasks, seen templates; the tasks
package guarantees train and test episodes never coincide). Steps the plan marks as the
method's are kept as demonstrations; the others (held-out sub-tasks the oracle performs
to keep the sequence going) are dropped, as in Deng et al.'s dataset builder. A dataset
is cached by its generation parameters, so `harness run` generates it once.

Two processes asking for the same dataset take turns on a lock beside it: the second
waits, then finds and checks the first one's dataset instead of writing it again.
"""

from __future__ import annotations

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
from tasks import get_task
from tasks.plan import EpisodePlan

DEMO_FORMAT = 1  # bump when what a demonstration contains changes meaning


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
        return {"demo_format": DEMO_FORMAT, "task": self.task, "split": "train",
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
    task = get_task(config.task)
    parameters = config.parameters()
    path = config.out or dataset_path_for(config.cache_dir / "datasets", parameters)
    writable_directory(config.cache_dir, "the cache")
    writable_directory(path.parent, "the dataset's directory")
    with exclusive_lock(path.parent / f".{path.name}.lock", f"dataset {path}", wait=True):
        if path.exists():
            # the parameters, then every file's checksum, or a one-line DatasetError
            DemoDataset(path, expected_parameters=parameters).verify_files()
            return path
        _write_demos(config, task, parameters, path)
    return path


def _write_demos(config: DemoConfig, task, parameters: dict, path: Path) -> None:
    plans = [task.plan("train", config.seed + e) for e in range(config.episodes)]
    specs = [RolloutSpec(plan=p, method="oracle", sim_preset=config.sim_preset,
                         camera=config.camera, state_cache=str(config.cache_dir / "states"),
                         keep_frames=True) for p in plans]
    pending: dict[int, RolloutResult] = {}
    next_index, skipped = 0, []
    bar = tqdm(total=len(plans), desc=f"demos ({config.task})", unit="ep",
               disable=not config.progress)
    with DatasetWriter(path, parameters, software_versions()) as writer:
        # rollouts finish out of order; episodes are written in seed order (same bytes)
        for k, result in isolated_map(rollout, specs, workers=config.workers):
            pending[k] = result
            bar.update()
            while next_index in pending:
                episode = _episode(plans[next_index], pending.pop(next_index), config.camera)
                if episode is None:
                    skipped.append(plans[next_index].seed)
                else:
                    writer.add_episode(episode)
                next_index += 1
    bar.close()
    if skipped:
        print(f"warning: {len(skipped)} demo episodes diverged and were left out "
              f"(seeds {skipped})")
