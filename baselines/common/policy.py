"""A learned method's policy: one network for every episode of a run, stateless, saved as a
shared checkpoint (baselines/common/checkpoint.py) under `POLICY_DIR`.

Acting is the method's `Learner.act` (baselines/common/learner.py), one forward pass over
a batch. On the CPU, whether a matrix multiply or a convolution gives a row the same bits
depends on the batch's shape (and the thread count), not on what the other rows hold. The
trained maps are smooth, so their best pixel often leads the next by less than that
noise, and an argmax could flip: results would then depend on `--workers` and on which
observations happen to wait together, which harness/executors/episode_servers.py forbids.
So every pass has one shape: `act_batch` runs one pass per `PASS_BATCH` waiting
observations, the last pass filled up with copies of its last observation, and acting on
one observation alone is the same pass. Each action is then the same, bit for bit, in any
batch (tests/baselines/common/test_act_batch.py; docs/architecture.md, "Batching across
episodes"). What filling costs: on the CPU a pass of 8 takes about as long as 8 passes of
one, so a lone observation pays up to a second for a `small` model (docs/architecture.md
gives the measured rates), against several seconds of physics per action; on a GPU (not
measured here) a pass's time grows far less with its rows. `forward` is one pass over
exactly the observations given; benchmarks/act_throughput.py measures both.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from baselines.common.checkpoint import save_checkpoint
from baselines.common.image_metrics import Prediction
from baselines.common.learner import Learner
from baselines.common.readout import Maps
from baselines.common.text import TextEncoder
from harness.methods.base import Policy
from harness.types import Action, Observation

POLICY_DIR = "policy"
PASS_BATCH = 8  # observations per forward pass, always (module docstring)


def clear_text_caches(model: torch.nn.Module) -> None:
    """Forget every frozen text tower's cached outputs (after new weights are loaded)."""
    for module in model.modules():
        if isinstance(module, TextEncoder):
            module.clear_cache()


class LearnedPolicy(Policy):
    """One network for every episode of a run, stateless.

    config: the method's typed config; checkpoint_config: the JSON the checkpoint holds
    (what `LearnedMethod.load` rebuilds the network from); data_digest and epoch: what it
    was trained on and for how long ("" and 0 untrained).
    """

    def __init__(self, learner: Learner, model: torch.nn.Module, config: Any,
                 checkpoint_config: dict[str, Any], data_digest: str = "",
                 epoch: int = 0) -> None:
        self.learner = learner
        self.model = model.eval()
        self.typed_config = config
        self.config = checkpoint_config
        self.data_digest = data_digest
        self.epoch = epoch
        self._last: Callable[[], Maps] | None = None

    @property
    def device(self) -> torch.device:
        """Where the network's weights are (an observation's tensors go there)."""
        return next(self.model.parameters()).device

    def act(self, observation: Observation) -> Action:
        return self.act_batch([observation])[0]

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        """One forward pass per `PASS_BATCH` observations, each of the same shape (module
        docstring): the actions do not depend on which observations share a pass."""
        actions: list[Action] = []
        for start in range(0, len(observations), PASS_BATCH):
            chunk = observations[start:start + PASS_BATCH]
            filled = chunk + [chunk[-1]] * (PASS_BATCH - len(chunk))
            actions += self.forward(filled)[:len(chunk)]
        return actions

    def forward(self, observations: list[Observation]) -> list[Action]:
        """The actions of ONE forward pass over exactly `observations`: bit for bit those
        of `act_batch` only for a batch of `PASS_BATCH` (module docstring). A frozen text
        tower encodes each new instruction alone first, so its cached output never
        depends on the batch."""
        if not observations:
            return []
        for module in self.model.modules():
            if isinstance(module, TextEncoder):
                module.remember([o.instruction for o in observations])
        with torch.no_grad():
            actions, last = self.learner.act(self.model, self.typed_config, observations)
        self._last = last
        return actions

    def last_heatmaps(self) -> dict[str, Any] | None:
        """The pick and place maps of the last observation acted on (harness/methods/
        base.py's picture hook; `harness render --heatmaps`)."""
        return None if self._last is None else self._last()

    def predictions(self, observations: list[Observation]) -> list[Prediction]:
        """Every arm's maps and read-out for each observation, from passes of the shape
        `act_batch` runs (so the read-out is bit for bit the one acting gives), for the
        image metrics (baselines/common/image_metrics.py); ValueError (one line) for a
        method that gives none (`Learner.predict`)."""
        if self.learner.predict is None:
            raise ValueError(f"method {self.learner.name!r} gives no maps to score "
                             "(its Learner has no predict); methods that do: bifold, "
                             "bifold_no_context, deng")
        predictions: list[Prediction] = []
        for start in range(0, len(observations), PASS_BATCH):
            chunk = observations[start:start + PASS_BATCH]
            filled = chunk + [chunk[-1]] * (PASS_BATCH - len(chunk))
            for module in self.model.modules():
                if isinstance(module, TextEncoder):
                    module.remember([o.instruction for o in filled])
            with torch.no_grad():
                predictions += self.learner.predict(self.model, self.typed_config,
                                                    filled)[:len(chunk)]
        return predictions

    def save(self, directory: str | Path) -> None:
        save_checkpoint(Path(directory) / POLICY_DIR, self.config, self.model,
                        epoch=self.epoch, data_digest=self.data_digest)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.learner.name, "config": self.config}
