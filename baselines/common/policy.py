"""What a learned method's policy shares: one network for every episode of a run, stateless,
saved as a shared checkpoint (baselines/common/checkpoint.py) under `POLICY_DIR`.

    class BiFoldPolicy(NetworkPolicy):
        policy_name = "bifold"
        def act(self, observation): ...

A subclass adds how it acts; `<method>.training.load_policy` reads the checkpoint back.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import torch

from baselines.common.checkpoint import save_checkpoint
from harness.methods.base import Policy

POLICY_DIR = "policy"


class NetworkPolicy(Policy):
    """One network for every episode of a run (`Method.batched`), stateless.

    config: the checkpoint's config (what `load_policy` rebuilds the network from);
    data_digest and epoch: what it was trained on and for how long ("" and 0 untrained).
    """

    policy_name: ClassVar[str]  # describe()'s "policy"

    def __init__(self, model: torch.nn.Module, config: dict[str, Any], data_digest: str = "",
                 epoch: int = 0) -> None:
        self.model = model.eval()
        self.config = config
        self.data_digest = data_digest
        self.epoch = epoch

    @property
    def device(self) -> torch.device:
        """Where the network's weights are (an observation's tensors go there)."""
        return next(self.model.parameters()).device

    def save(self, directory: str | Path) -> None:
        save_checkpoint(Path(directory) / POLICY_DIR, self.config, self.model,
                        epoch=self.epoch, data_digest=self.data_digest)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.policy_name, "config": self.config}
