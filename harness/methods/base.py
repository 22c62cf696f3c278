"""The one policy interface every method implements, built-in or plugin.

A `Method` is the factory side (train, load, build untrained); a `Policy` is what acts in
an episode. The protocol code only ever sees these two, found by name in the registry.
"""

from __future__ import annotations

import inspect
import json
from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from harness.types import Action, Observation


class Policy(ABC):
    """Acts in episodes: `reset()` at each episode start, then `act()` once per step."""

    def reset(self) -> None:  # noqa: B027 - stateless policies need no reset
        """Called at the start of every episode."""

    @abstractmethod
    def act(self, observation: Observation) -> Action:
        """The pick/place (pixels, per arm) for this observation."""

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        """One action per observation, for the episodes running at once.

        A batched method (`Method.batched`) overrides this to run its model once on the
        whole batch; the default acts on each observation in turn. The actions must not
        depend on which observations share a batch: results may not depend on --workers.
        """
        return [self.act(observation) for observation in observations]

    def last_heatmaps(self) -> dict[str, Any] | None:
        """Optional: the pick and place heatmaps behind the last action, for pictures.

        A method that predicts heatmaps overrides this to return `{"pick": HxW array,
        "place": HxW array}` (any scale, higher is more likely; `harness render
        --heatmaps` normalises each map and stretches it over the frame) for the
        observation of its last `act` call. Only pictures call it; evaluation never
        does. The default, None, means "no heatmaps": plugins written before it need
        no change.
        """
        return None

    def save(self, directory: str | Path) -> None:
        """Write what `Method.load` needs to rebuild this policy."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        (directory / "policy.json").write_text(json.dumps(self.describe(), indent=2) + "\n")

    def describe(self) -> dict[str, Any]:
        return {"policy": type(self).__name__}


def declared_subgoals(method: Method | type[Method],
                      frames: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """The subgoal frames `method`'s observations carry: all of `frames` when it declares
    `subgoal_frames`, none otherwise (README, "What each method sees")."""
    return tuple(frames) if method.subgoal_frames else ()


def check_config_keys(method: str, config: dict[str, Any], valid: tuple[str, ...]) -> None:
    """ValueError naming unknown config keys: a misspelt option must not be ignored."""
    unknown = sorted(set(config) - set(valid))
    if unknown:
        raise ValueError(f"unknown {method} config {unknown}; valid keys: "
                         f"{', '.join(valid) if valid else '(none)'}")


class Method(ABC):
    """A registered method: how to get a policy, trained or not.

    Class attributes tell the harness what it may give the method:

    - `needs_training`: the run command trains before evaluating;
    - `privileged`: may read simulator truth in `Observation.privileged` (the oracle);
      its policy then lives in each episode's server process, one per episode. Every
      other method's observations hold None there;
    - `batched`: one policy, loaded once in the evaluating process, acts on the
      observations of every running episode at once through `Policy.act_batch`. Such a
      policy keeps no per-episode state: it derives any randomness from
      `Observation.episode_seed` and `step_index`. When False (the default, and what
      plugins written before it get), each episode has its own policy, built or loaded
      with the episode's seed and `reset()` at the episode's start;
    - `context_frames`: how many previous keyframes each observation carries (BiFold's
      H = 3; 0 for a method that never looks back, which also sends less data);
    - `subgoal_frames`: each observation carries `Observation.subgoals`, the oracle
      reference's depth after every step of the episode (Foldsformer's goal images). They
      show the folds to be made, the held-out one on `ut` included, so a method gets them
      only by declaring them; when False (the default, and what plugins written before it
      get) `subgoals` is the empty tuple;
    - `not_applicable_splits`: evaluation splits the method cannot be evaluated on, each
      with the reason (Foldsformer, goal-image conditioned, reads no instruction:
      `{"usi": ..., "ut": ...}`). `harness eval` runs no episode of them and marks them
      "not applicable" in summary.json and in tables, instead of scoring them; empty (the
      default, and what plugins written before it get) means every split applies.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    needs_training: ClassVar[bool] = False
    privileged: ClassVar[bool] = False
    batched: ClassVar[bool] = False
    context_frames: ClassVar[int] = 3
    subgoal_frames: ClassVar[bool] = False
    not_applicable_splits: ClassVar[dict[str, str]] = {}  # split -> why
    # typed options (harness.methods.config): a dataclass, named instances of it, and the
    # preset used when none is asked for (None: the dataclass's defaults)
    config_class: ClassVar[type | None] = None
    presets: ClassVar[dict[str, Any]] = {}
    default_preset: ClassVar[str | None] = None
    # what a preset lacks against the published model, for table rows ("BiFold (small:
    # CPU, vision from scratch)"); a preset not named here is shown by its name alone
    preset_notes: ClassVar[dict[str, str]] = {}

    @abstractmethod
    def build(self, config: dict[str, Any], seed: int) -> Policy:
        """An untrained (or scripted) policy."""

    def train(self, dataset: Any, config: dict[str, Any], out_dir: Path, seed: int,
              device: str = "cpu") -> Policy:
        """Train on a demonstration dataset; scripted methods just build.

        `out_dir` receives the checkpoints and logs (the harness saves the returned policy
        there too); `device` is "cpu", "cuda" or "auto". Plugins written before this
        signature, `train(dataset, config, seed)`, are still called that way.
        """
        return self.build(config, seed)

    def load(self, directory: str | Path, seed: int = 0) -> Policy:
        """Rebuild a saved policy; scripted methods rebuild from the saved config."""
        path = Path(directory) / "policy.json"
        config = json.loads(path.read_text()).get("config", {}) if path.exists() else {}
        return self.build(config, seed)

    def export(self, checkpoint: Path, out: Path) -> Path:
        """Write the release of a training directory (harness/methods/release.py: what a
        user needs to evaluate it, without optimiser state or what its config rebuilds) to
        `out`, and return it; `load` must then take `out` as it takes `checkpoint`.
        A method with nothing trained to keep has no release (ValueError)."""
        raise ValueError(f"method {self.name!r} has no trained weights to export; "
                         "`harness export` takes a learned method's training directory")


def train_policy(method: Method, dataset: Any, config: dict[str, Any], out_dir: Path,
                 seed: int, device: str) -> Policy:
    """`method.train` with the current signature, or the one plugins were written for.

    Plugins from before `out_dir` and `device` define `train(dataset, config, seed)`;
    they keep working, and the harness saves their policy as before.
    """
    parameters = inspect.signature(method.train).parameters
    if "out_dir" in parameters:
        return method.train(dataset, config, out_dir=out_dir, seed=seed, device=device)
    return method.train(dataset, config, seed)
