"""A learned method's policy: one network for every episode of a run, stateless, saved as a
shared checkpoint (baselines/common/checkpoint.py) under `POLICY_DIR`.

`act_batch` runs ONE forward pass for all the observations waiting (`Method.batched`:
harness/executors/episode_servers.py collects them from every episode server). On the CPU
that pass gives logits that differ in their last bits from acting on each observation
alone: the matrix-multiply and convolution kernels block their sums by batch size. Results
may not depend on `--workers` or on which observations happen to wait together, so an
action counts only where its argmaxes stand clear of that noise: where an argmax's
decision margin (baselines/common/readout.py `decision_margins`) is below
`BATCH_MARGIN`, a near tie, the observation is acted on again alone. Each action is then
the one acting alone gives (tests/baselines/common/test_act_batch.py checks it bit for bit,
and that the batch noise stays far below the margin); `rechecked` counts the second
passes, and benchmarks/act_throughput.py prints the throughput and the recheck rate.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from baselines.common.checkpoint import save_checkpoint
from baselines.common.learner import Learner
from baselines.common.readout import Maps, Readout
from baselines.common.text import TextEncoder
from harness.methods.base import Policy
from harness.types import Action, Observation

POLICY_DIR = "policy"

# An argmax is trusted from a batched pass when its best score leads the runner-up by this
# fraction of the map's largest magnitude. The batch noise measured on every method's
# maps is below 1e-6 of it (tests/baselines/common/test_act_batch.py bounds it at 1e-5).
BATCH_MARGIN = 1e-4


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
        self.rechecked = 0  # observations acted on again alone after a batched pass

    @property
    def device(self) -> torch.device:
        """Where the network's weights are (an observation's tensors go there)."""
        return next(self.model.parameters()).device

    def act(self, observation: Observation) -> Action:
        return self.act_batch([observation])[0]

    def act_batch(self, observations: list[Observation]) -> list[Action]:
        """One forward pass over all the observations, then a pass alone for each whose
        decision margin is below `BATCH_MARGIN` (module docstring: why)."""
        readout = self.readout(observations)
        if len(observations) < 2:
            return readout.actions
        actions = list(readout.actions)
        near_ties = torch.nonzero(~(readout.margins >= BATCH_MARGIN)).flatten().tolist()
        for i in near_ties:
            alone = self.readout([observations[i]])
            actions[i] = alone.actions[0]
            self.rechecked += 1
        if not near_ties or near_ties[-1] != len(observations) - 1:
            self._last = readout.maps  # the picture maps of the last observation
        return actions

    def readout(self, observations: list[Observation]) -> Readout:
        """ONE forward pass over `observations` and its read-out (actions, the last one's
        maps, margins); keeps the maps for `last_heatmaps`. A frozen text tower encodes
        each new instruction alone first, so its cached output never depends on the batch."""
        if not observations:
            return Readout([], dict, ())
        for module in self.model.modules():
            if isinstance(module, TextEncoder):
                module.remember([o.instruction for o in observations])
        with torch.no_grad():
            readout = self.learner.act(self.model, self.typed_config, observations)
        self._last = readout.maps
        return readout

    def last_heatmaps(self) -> dict[str, Any] | None:
        """The pick and place maps of the last observation acted on (harness/methods/
        base.py's picture hook; `harness render --heatmaps`)."""
        return None if self._last is None else self._last()

    def save(self, directory: str | Path) -> None:
        save_checkpoint(Path(directory) / POLICY_DIR, self.config, self.model,
                        epoch=self.epoch, data_digest=self.data_digest)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.learner.name, "config": self.config}
