"""`LearnedMethod`: the one Method skeleton every learned baseline declares itself with.

A method's `method.py` subclasses it with its config class, presets and the module of its
`Learner` (baselines/common/learner.py: model builder, loss, sample view, act); this
class does the rest the same way for all of them: build (untrained), train on the shared
trainer (baselines/common/trainer.py), save, load and act through
`LearnedPolicy` (baselines/common/policy.py).

Light at import (no torch): the `harness.methods` entry points name the method classes,
and `harness list` must not pay for torch (tests/plugin_package/centre_plugin/
tiny_heatmap.py is the pattern). The torch side is imported inside build / train / load.

The config is typed from the command line's JSON object to the checkpoint: the harness
hands `build` and `train` the resolved JSON object (harness/methods/config.py); it becomes
the method's config class once, which is the `TrainingOptions` the trainer reads, and
becomes JSON again only when written (`checkpoint_config`).
"""

from __future__ import annotations

import importlib
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from harness.methods.base import Method, Policy
from harness.methods.release import is_release

if TYPE_CHECKING:
    from baselines.common.learner import Learner
    from baselines.common.policy import LearnedPolicy

CONTEXT_KEY = "context_frames"


class LearnedMethod(Method):
    """A trained network's method (module docstring).

    A subclass declares its config class, presets and learner (the module path holding
    its `LEARNER`) as class keywords, and its `description`:

        class DengMethod(LearnedMethod, config=DengConfig, presets=PRESETS,
                         learner="baselines.deng.learner"):
            description = "..."

    and, where they differ from the defaults here, `context_frames` and `subgoal_frames`,
    which also shape its training samples. `checkpoint_context`: the checkpoint config
    records `context_frames` beside the config (BiFold's, whose two methods share one
    config class), and a loaded model takes it from there.
    """

    needs_training = True
    batched = True
    default_preset = "small"
    # the current frame and the instruction only: what every learned baseline but BiFold
    # sees (Method's default is BiFold's H = 3, harness/methods/base.py)
    context_frames: ClassVar[int] = 0
    learner: ClassVar[str] = ""
    checkpoint_context: ClassVar[bool] = False

    def __init_subclass__(cls, *, config: type | None = None,
                          presets: dict[str, Any] | None = None, learner: str = "",
                          **kwargs: Any) -> None:
        """The class keywords of the declaration (class docstring); a subclass of a
        declared method (bifold_no_context) inherits them."""
        super().__init_subclass__(**kwargs)
        if config is not None:
            cls.config_class = config
        if presets is not None:
            cls.presets = presets
        if learner:
            cls.learner = learner

    # -- the parts ------------------------------------------------------------------------

    def parts(self) -> Learner:
        """The method's Learner (imports torch)."""
        return importlib.import_module(self.learner).LEARNER

    def typed(self, config: dict[str, Any]) -> Any:
        """The harness's JSON config as the method's config class."""
        assert self.config_class is not None
        return self.config_class(**config)

    def checkpoint_config(self, config: Any, context_frames: int) -> dict[str, Any]:
        """The JSON a checkpoint (and `describe()`) holds for `config`."""
        stored = asdict(config)
        if self.checkpoint_context:
            stored[CONTEXT_KEY] = context_frames
        return stored

    def from_checkpoint(self, stored: dict[str, Any]) -> tuple[Any, int]:
        """(config, context_frames) of a checkpoint config; options it lacks (written
        before they existed) take their defaults."""
        if not self.checkpoint_context:
            return self.typed(stored), self.context_frames
        config = {k: v for k, v in stored.items() if k != CONTEXT_KEY}
        return self.typed(config), int(stored[CONTEXT_KEY])

    def new_model(self, config: Any, context_frames: int, seed: int, loading: bool = False):
        """The network, its initial weights drawn from `seed` (imports torch)."""
        from baselines.common.trainer import seed_everything

        seed_everything(seed)  # the initial weights are drawn from `seed`
        return self.parts().model(config, context_frames, loading)

    def _policy(self, model: Any, config: Any, context_frames: int,
                stored: dict[str, Any] | None = None, data_digest: str = "",
                epoch: int = 0) -> LearnedPolicy:
        from baselines.common.policy import LearnedPolicy

        stored = self.checkpoint_config(config, context_frames) if stored is None else stored
        return LearnedPolicy(self.parts(), model, config, stored, data_digest, epoch)

    # -- Method ---------------------------------------------------------------------------

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        """An untrained policy (random weights): for smoke tests and benchmarks."""
        typed = self.typed(config)
        return self._policy(self.new_model(typed, self.context_frames, seed), typed,
                            self.context_frames)

    def datasets(self, dataset: Any, config: Any, seed: int) -> tuple[Any, Any]:
        """(train, validation) samples, split by episode, the shared augmentation on
        train, in the method's view (`Learner.samples`)."""
        from baselines.common.data import split_views

        parts = self.parts()
        samples = parts.samples
        view = (lambda base: base) if samples is None else (
            lambda base: samples(base, config))
        return split_views(dataset, view, augment=config.augment,
                           val_fraction=config.val_fraction, seed=seed,
                           context_frames=self.context_frames,
                           with_subgoals=self.subgoal_frames, with_rgb=parts.reads_rgb)

    def for_data(self, config: Any, dataset: Any) -> Any:
        """`config` for training on `dataset`: as it is unless some step of the dataset
        moves the left arm (a bimanual task's, docs/bimanual.md), which trains the
        method's two-arm heads (`Learner.two_arms`); a method without them refuses it in
        one line. A one-arm dataset gives exactly the config as it is."""
        datasets = dataset if isinstance(dataset, (list, tuple)) else [dataset]
        if not any("left" in d.training_arms() for d in datasets):
            return config
        two_arms = self.parts().two_arms
        if two_arms is None:
            raise ValueError(f"method {self.name!r} acts with the right arm only; this "
                             "dataset's steps move the left arm too (a bimanual task)")
        return two_arms(config)

    def train(self, dataset: Any, config: dict[str, Any], out_dir: Path, seed: int,
              device: str = "cpu") -> Policy:
        """Train with the shared trainer; a killed training resumes from its last epoch."""
        from baselines.common.policy import clear_text_caches
        from baselines.common.trainer import TrainingRun, train_method

        typed = self.for_data(self.typed(config), dataset)
        frames = self.context_frames
        model = self.new_model(typed, frames, seed)
        digest, epochs = train_method(model, self.parts().loss(typed),
                                      self.datasets(dataset, typed, seed), dataset, typed,
                                      TrainingRun(seed=seed, device=device),
                                      self.checkpoint_config(typed, frames), out_dir)
        clear_text_caches(model)
        return self._policy(model.cpu(), typed, frames, data_digest=digest, epoch=epochs)

    def converts_official_weights(self) -> bool:
        """Whether `load_official` can rename a state_dict of the method's official code
        (its Learner names them; imports torch)."""
        return self.parts().official is not None

    def load_official(self, path: str | Path, config: dict[str, Any],
                      seed: int = 0) -> Policy:
        """A policy from a state_dict file saved by the method's official code: the model
        built from `config` (the architecture those weights fit: the `paper` preset), its
        weights renamed from the official ones (the Learner's `official` names)."""
        from baselines.common.official_weights import (
            OfficialWeightsError,
            convert_state_dict,
            read_state_dict,
        )
        from baselines.common.policy import clear_text_caches

        parts = self.parts()
        if parts.official is None:
            raise OfficialWeightsError(f"method {self.name!r} converts no official weights; "
                                       "give --checkpoint the directory `harness train` wrote")
        typed = self.typed(config)
        model = self.new_model(typed, self.context_frames, seed, loading=True)
        state = convert_state_dict(read_state_dict(path), parts.official(typed, model), model,
                                   source=str(path))
        model.load_state_dict(state)
        clear_text_caches(model)
        return self._policy(model, typed, self.context_frames)

    def load(self, directory: str | Path, seed: int = 0) -> Policy:
        """Rebuild a policy saved by `LearnedPolicy.save` (a run's `checkpoint/`), or the
        one a release of it holds (harness/methods/release.py), to the same bits."""
        from baselines.common.checkpoint import load_checkpoint, read_checkpoint
        from baselines.common.policy import POLICY_DIR, clear_text_caches

        if is_release(directory):
            from baselines.common.release import load_release

            return load_release(self, directory)
        path = Path(directory) / POLICY_DIR
        info = read_checkpoint(path)
        config, frames = self.from_checkpoint(info.config)
        model = self.new_model(config, frames, 0, loading=True)
        load_checkpoint(path, model)
        clear_text_caches(model)
        return self._policy(model, config, frames, dict(info.config), info.data_digest,
                            info.epoch)

    def export(self, checkpoint: Path, out: Path) -> Path:
        """The release of the training directory `checkpoint` (its policy's trained
        tensors less those the config rebuilds: baselines/common/release.py)."""
        from baselines.common.release import export_release

        return export_release(self, Path(checkpoint), Path(out))
