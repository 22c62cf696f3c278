"""Training and loading CLIPort on the shared foundation (baselines/common): the dataset,
the seeded resumable trainer and the checkpoint format.

Loss (CLIPort's): the attention's cross-entropy over the pixels, with the demonstrated
pick's pixel as the one-hot label, plus the transport's cross-entropy over pixels x
rotations, with the demonstrated place's pixel in the unrotated bin (the harness's
actions carry no gripper yaw); the transport crops around the demonstrated pick, as
CLIPort trains it. Each is summed over its classes and averaged over the batch (CLIPort
found a mean over the classes to work equally well: a constant factor).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from baselines.cliport.config import CLIPortConfig
from baselines.cliport.data import CLIPortSamples
from baselines.cliport.model import CLIPortModel
from baselines.cliport.policy import CLIPortPolicy
from baselines.common.checkpoint import load_checkpoint, read_checkpoint
from baselines.common.data import split_views
from baselines.common.policy import POLICY_DIR
from baselines.common.trainer import seed_everything, train_method

RIGHT = 1  # the acting arm's row in the dataset's per-arm labels ("left", "right")


def build_model(config: CLIPortConfig, seed: int) -> CLIPortModel:
    """The network with its initial weights drawn from `seed`."""
    seed_everything(seed)
    return CLIPortModel(config)


def pixel_index(points_uv: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """(B, 2) (u, v) points -> (B,) row-major indices of the pixels holding them."""
    cols = points_uv[:, 0].floor().long().clamp(0, width - 1)
    rows = points_uv[:, 1].floor().long().clamp(0, height - 1)
    return rows * width + cols


def forward_batch(model: nn.Module, batch: dict[str, Any]
                  ) -> tuple[torch.Tensor, torch.Tensor]:
    """(pick (B, H, W), place (B, A, H, W)) logits, the transport around the labels' picks."""
    return model(batch["rgb"], batch["height"], batch["instruction"],
                 batch["pick_px"][:, RIGHT])


def loss_function(config: CLIPortConfig):
    """Pick cross-entropy plus place cross-entropy on one-hot labels (module docstring)."""

    def loss_fn(model: nn.Module, batch: dict[str, Any]) -> torch.Tensor:
        pick, place = forward_batch(model, batch)
        h, w = pick.shape[-2:]
        pick_label = pixel_index(batch["pick_px"][:, RIGHT], h, w).to(pick.device)
        # the unrotated bin comes first, so its pixel's index over (A, H, W) is the same
        place_label = pixel_index(batch["place_px"][:, RIGHT], h, w).to(place.device)
        return (F.cross_entropy(pick.flatten(1).float(), pick_label)
                + F.cross_entropy(place.flatten(1).float(), place_label))

    return loss_fn


def datasets(dataset: Any, config: CLIPortConfig, seed: int
             ) -> tuple[CLIPortSamples, CLIPortSamples]:
    """(train, validation) splits, by episode, with the shared augmentation on train."""
    return split_views(dataset, CLIPortSamples, augment=config.augment,
                       val_fraction=config.val_fraction, seed=seed)


def train_policy(dataset: Any, config: CLIPortConfig, out_dir: Path, seed: int,
                 device: str) -> CLIPortPolicy:
    """Train with the shared trainer; a killed training resumes from its last epoch."""
    model = build_model(config, seed)
    digest, epochs = train_method(model, loss_function(config), datasets(dataset, config, seed),
                                  dataset, config.trainer_config(seed, device), asdict(config),
                                  out_dir)
    model.sentence.clear_cache()
    return CLIPortPolicy(model.cpu(), asdict(config), digest, epochs)


def build_policy(config: CLIPortConfig, seed: int) -> CLIPortPolicy:
    """An untrained policy (random heads): for smoke tests and benchmarks."""
    return CLIPortPolicy(build_model(config, seed), asdict(config))


def load_policy(directory: Path) -> CLIPortPolicy:
    """Rebuild a policy saved by `CLIPortPolicy.save` (a run's `checkpoint/` directory)."""
    info = read_checkpoint(directory / POLICY_DIR)
    model = build_model(CLIPortConfig(**info.config), 0)
    load_checkpoint(directory / POLICY_DIR, model)
    model.sentence.clear_cache()
    return CLIPortPolicy(model, info.config, info.data_digest, info.epoch)
