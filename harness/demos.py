"""`harness demos`: oracle rollouts of the training split, written as a dataset.

Training episodes use the `train` split only (seen templates; every sub-task choice, the
held-out ones included, as in Deng et al.'s generator; the tasks package guarantees train
and test episodes never coincide). Every step of a demonstration is stored: the ones the
plan marks as the method's are its training steps; the flagged ones (held-out sub-tasks the
oracle performs to keep the sequence going) are not trained on, as in Deng's dataset
builder, but they are the context and subgoals of the steps after them, as in evaluation.
A demonstration without a training step is stored too and counts toward the episode count
(docs/protocol.md). A rollout that diverged is left out, with a warning.

`task="all"` writes one dataset with `episodes` demonstrations of every task, in task then
seed order: Deng and BiFold train one model on all five tasks (`All_{n}.pkl`). A dataset is
cached by its generation parameters, so `harness run` generates it once.

A killed run loses no finished rollout: each is kept in the cache as it finishes, and the
next run with the same parameters rolls out only the rest (harness/protocol/
finished_rollouts.py); the bytes are those of one uninterrupted run.

Two processes asking for the same dataset take turns on a lock beside it: the second
waits, then finds and checks the first one's dataset instead of writing it again.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

from tqdm import tqdm

from harness.camera import Camera
from harness.data import (
    DatasetWriter,
    DemoDataset,
    DemoEpisode,
    DemoStep,
    dataset_path_for,
    software_versions,
)
from harness.data.cache import DIGEST_CHARS
from harness.executors import Executor, get_executor
from harness.protocol.episodes import RolloutResult, RolloutSpec
from harness.protocol.finished_rollouts import FinishedRollouts
from harness.protocol.revisions import generator_revision_fields
from harness.sim.config import get_preset
from harness.util.counts import require_at_most, require_positive, require_seed
from harness.util.jsonvalues import parameters_digest
from harness.util.locks import exclusive_lock
from harness.util.paths import writable_directory
from tasks import expand_tasks, get_task
from tasks.plan import EpisodePlan

# 2: held-out choices drawn, as Deng's generator; multi-task `all`
# 3: every step of every demonstration (training flag, both arms, final frame; dataset
#    format_version 3), episodes without a training step stored too
DEMO_FORMAT = 3
MAX_DEMOS = 10_000  # per task: 100 times Deng's 100, and a bound on the plans made up front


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
    # where the rollouts run (harness/executors); not a parameter: same bytes anywhere
    executor: str = "local"
    ray_address: str | None = None

    def __post_init__(self) -> None:
        require_positive(episodes=self.episodes, workers=self.workers)
        require_at_most(MAX_DEMOS, episodes=self.episodes)
        require_seed(self.seed)

    def parameters(self) -> dict:
        """The dataset's cache key: every input, and the revisions of the code that turns
        them into bytes (the simulator's inside `sim_config`; harness/protocol/revisions.py)."""
        return {"demo_format": DEMO_FORMAT, "task": self.task,
                "tasks": list(expand_tasks(self.task)), "split": "train",
                "episodes": self.episodes, "seed": self.seed, "sim_preset": self.sim_preset,
                "sim_config": get_preset(self.sim_preset).key(),
                "camera": self.camera.to_dict(), **generator_revision_fields()}


#: the arm the oracle acts with on a unimanual step: `OraclePolicy` returns `Action.single`
#: (the right arm); a bimanual step's arms are named in `StepOutcome.arms`
ORACLE_ARM = "right"


def _episode(plan: EpisodePlan, result: RolloutResult, camera: Camera) -> DemoEpisode | None:
    """Every step of the oracle's rollout of `plan` as a demonstration, with the final
    frame; None when the rollout did not finish (diverged)."""
    if not result.ok:
        return None
    if len(result.steps) != len(plan.steps) or result.final_frame is None:
        raise RuntimeError(f"{plan.task}/{plan.seed}: the rollout kept {len(result.steps)} "
                           f"of {len(plan.steps)} steps and no final frame; demonstrations "
                           "need RolloutSpec.oracle's keep_frames")
    steps = []
    for step, o in zip(plan.steps, result.steps, strict=True):
        if o.frame is None or o.pick_px is None or o.index != step.index:
            raise RuntimeError(f"{plan.task}/{plan.seed} step {step.index}: the oracle's "
                               "step has no frame or action")
        fields = dict(instruction=o.instruction, subtask=step.subtask, index=step.index,
                      training=step.method_acts, rgb=o.frame.rgb, depth=o.frame.depth,
                      mask=o.frame.mask, positions_before=o.positions_before,
                      positions_after=o.positions_after)
        if hasattr(step, "arms"):  # a bimanual step: the arms the oracle moved, by name
            steps.append(DemoStep.from_arms(
                {a.arm: (a.pick_px, a.place_px, a.pick_world, a.place_world) for a in o.arms},
                **fields))
        else:
            steps.append(DemoStep.one_arm(ORACLE_ARM, o.pick_px, o.place_px, o.pick_world,
                                          o.place_world, **fields))
    final = result.final_frame
    return DemoEpisode(task=plan.task, subtask=plan.subtask, split=plan.split, seed=plan.seed,
                       cloth=asdict(plan.cloth), camera=camera.to_dict(), steps=tuple(steps),
                       final_rgb=final.rgb, final_depth=final.depth, final_mask=final.mask)


def generate_demos(config: DemoConfig) -> Path:
    """The dataset's path: found in the cache (parameters checked) or generated now."""
    parameters = config.parameters()
    path = config.out or dataset_path_for(config.cache_dir / "datasets", parameters)
    writable_directory(config.cache_dir, "the cache")
    writable_directory(path.parent, "the dataset's directory")
    executor = get_executor(config.executor, config.ray_address)  # bad name: one line now
    with exclusive_lock(path.parent / f".{path.name}.lock", f"dataset {path}", wait=True):
        if path.exists():
            # the parameters, then every file's checksum, or a one-line DatasetError
            DemoDataset(path, expected_parameters=parameters).verify_files()
            return path
        _write_demos(config, parameters, path, executor)
    return path


def _write_demos(config: DemoConfig, parameters: dict, path: Path,
                 executor: Executor) -> None:
    plans = [get_task(name).plan("train", config.seed + e)
             for name in expand_tasks(config.task) for e in range(config.episodes)]
    specs = [RolloutSpec.oracle(p, config.sim_preset, config.camera,
                                str(config.cache_dir / "states")) for p in plans]
    # rollouts an earlier, interrupted run finished (harness/protocol/finished_rollouts.py)
    store = FinishedRollouts(config.cache_dir / "demo-rollouts"
                             / parameters_digest(parameters)[:DIGEST_CHARS])
    pending: dict[int, RolloutResult] = store.load(len(specs))
    missing = [k for k in range(len(specs)) if k not in pending]
    next_index, skipped = 0, []
    bar = tqdm(total=len(plans), initial=len(pending), desc=f"demos ({config.task})",
               unit="ep", disable=not config.progress)
    with DatasetWriter(path, parameters, software_versions()) as writer:

        def write_ready() -> None:
            # rollouts finish out of order; episodes are written in seed order (same bytes)
            nonlocal next_index
            while next_index in pending:
                plan, result = plans[next_index], pending.pop(next_index)
                episode = _episode(plan, result, config.camera)
                if episode is None:
                    skipped.append(f"{plan.task}/{plan.seed}")
                else:
                    writer.add_episode(episode)
                next_index += 1

        write_ready()
        for j, result in executor.rollouts([specs[k] for k in missing], config.workers):
            store.save(missing[j], result)
            pending[missing[j]] = result
            bar.update()
            write_ready()
    bar.close()
    store.remove()
    if skipped:
        print(f"warning: {len(skipped)} demo episodes diverged and were left out "
              f"({', '.join(skipped)})", file=sys.stderr)
