"""One checkpoint format for every learned method: a directory of four files.

    config.json         the run's configuration (canonical JSON), enough to rebuild the model
    model.safetensors   the model's state_dict (weights and buffers), safetensors
    optimizer.pt        optimiser (and optional AMP grad-scaler) state, `torch.save`
    state.json          epoch, data digest, `extra`, and the SHA-256 of the other three;
                        written last, so it marks a finished checkpoint

Atomic: the files are written into a temporary directory beside the target, which then
replaces the target by renames. A killed save leaves either the previous checkpoint or the
new one (or, killed between the two renames, no target but the previous checkpoint kept
as `.<name>.old-*`), never a mixture; and `load_checkpoint` rechecks every file against the
digests in state.json, so a torn or edited directory is refused in one line either way.

Devices: a checkpoint written on CUDA loads on a CPU-only machine. safetensors stores raw
bytes and no device at all (`save_model` copies CUDA tensors to the host), and its
`device` argument decides where the loaded tensors go; optimizer.pt, a pickle that does
record "cuda:0" per storage, is read with `torch.load(map_location=...)`, which puts
every storage on the requested device without consulting the recorded one.

Code: optimizer.pt is read with `weights_only=True`, torch's restricted unpickler (tensors,
numbers and containers: all an optimizer or grad-scaler state holds), so a crafted file is
refused in one line and none of it runs.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_model, save_model

from harness.data.manifest import file_digest
from harness.util.atomic_files import (
    fsync_file,
    new_file_mode,
    replace_directory,
    temporary_directory,
)
from harness.util.jsonvalues import canonical_json, jsonable

__all__ = [
    "CONFIG_FILE",
    "FILES",
    "MODEL_FILE",
    "OPTIMIZER_FILE",
    "STATE_FILE",
    "CheckpointError",
    "CheckpointInfo",
    "load_checkpoint",
    "read_checkpoint",
    "save_checkpoint",
]

CONFIG_FILE = "config.json"
MODEL_FILE = "model.safetensors"
OPTIMIZER_FILE = "optimizer.pt"
STATE_FILE = "state.json"
FILES = (CONFIG_FILE, MODEL_FILE, OPTIMIZER_FILE, STATE_FILE)
FORMAT = "fold-harness-checkpoint"
FORMAT_VERSION = 1


class CheckpointError(RuntimeError, ValueError):
    """A checkpoint directory is missing, incomplete, torn or of another format; the message
    is one line naming the directory and what is wrong (a ValueError too, which the command
    line prints as that one line)."""


@dataclass(frozen=True)
class CheckpointInfo:
    """What a checkpoint says about itself (read without touching the weights)."""

    path: Path
    config: dict[str, Any]
    epoch: int
    data_digest: str
    extra: dict[str, Any] = field(default_factory=dict)


def _write_text(path: Path, text: str) -> None:
    with open(path, "w", encoding="ascii") as handle:
        handle.write(text)


def save_checkpoint(directory: str | os.PathLike, config: Mapping[str, Any],
                    model: torch.nn.Module, optimizer: torch.optim.Optimizer | None = None,
                    *, epoch: int, data_digest: str, extra: Mapping[str, Any] | None = None,
                    scaler: Any | None = None) -> Path:
    """Write a complete checkpoint to `directory` atomically (replacing one already there).

    `config` and `extra` must be JSON data (no NaN); `scaler` is an optional
    `torch.amp.GradScaler` (anything with `state_dict()`). Returns the directory.
    """
    target = Path(directory)
    target.parent.mkdir(parents=True, exist_ok=True)
    config_text = canonical_json(dict(config))
    extra_data = jsonable(dict(extra or {}), "extra")
    tmp = temporary_directory(target.parent, f".{target.name}.partial-")  # umask mode
    try:
        _write_text(tmp / CONFIG_FILE, config_text)
        save_model(model, str(tmp / MODEL_FILE))
        os.chmod(tmp / MODEL_FILE, new_file_mode(tmp))  # safetensors writes 0600
        torch.save({"optimizer": None if optimizer is None else optimizer.state_dict(),
                    "scaler": None if scaler is None else scaler.state_dict()},
                   tmp / OPTIMIZER_FILE)
        state = {"format": FORMAT, "format_version": FORMAT_VERSION, "epoch": int(epoch),
                 "data_digest": str(data_digest), "extra": extra_data,
                 "sha256": {name: file_digest(tmp / name) for name in FILES[:3]}}
        _write_text(tmp / STATE_FILE, canonical_json(state))
        for name in FILES:
            fsync_file(tmp / name)
        replace_directory(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


def read_checkpoint(directory: str | os.PathLike) -> CheckpointInfo:
    """Check that `directory` holds a complete, untorn checkpoint and return its config and
    state (the weights are verified by digest but not loaded): build the model from
    `.config` first, then `load_checkpoint` into it."""
    path = Path(directory)
    if not path.is_dir():
        raise CheckpointError(f"no checkpoint at {path}: the directory does not exist")
    missing = [name for name in FILES if not (path / name).is_file()]
    if missing:
        raise CheckpointError(f"incomplete checkpoint {path}: missing {', '.join(missing)}")
    try:
        state = json.loads((path / STATE_FILE).read_text(encoding="ascii"))
        config = json.loads((path / CONFIG_FILE).read_text(encoding="ascii"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise CheckpointError(f"corrupt checkpoint {path}: unreadable JSON ({e})") from e
    if (not isinstance(state, dict) or state.get("format") != FORMAT
            or not isinstance(state.get("sha256"), dict)):
        raise CheckpointError(f"{path} is not a fold-harness checkpoint ({STATE_FILE})")
    if state.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path} has checkpoint format_version "
                              f"{state.get('format_version')!r}; this reads {FORMAT_VERSION}")
    for name in FILES[:3]:
        if state["sha256"].get(name) != file_digest(path / name):
            raise CheckpointError(f"torn checkpoint {path}: {name} does not match the digest "
                                  f"in {STATE_FILE}")
    return CheckpointInfo(path=path, config=config, epoch=int(state["epoch"]),
                          data_digest=str(state["data_digest"]),
                          extra=dict(state.get("extra") or {}))


def load_checkpoint(directory: str | os.PathLike, model: torch.nn.Module,
                    optimizer: torch.optim.Optimizer | None = None,
                    map_location: str | torch.device = "cpu", *,
                    scaler: Any | None = None, strict: bool = True) -> CheckpointInfo:
    """Load a checkpoint into `model` (and `optimizer`, `scaler` if given) after
    `read_checkpoint`'s checks. Tensors are read onto `map_location` whatever device wrote
    them, then copied into the model's own parameters (which stay on the model's device:
    move the model first). Missing or unexpected weights raise CheckpointError if `strict`.
    """
    info = read_checkpoint(directory)
    device = str(torch.device(map_location))
    try:
        load_model(model, str(info.path / MODEL_FILE), strict=strict, device=device)
    except RuntimeError as e:
        first = " ".join(str(e).split())
        raise CheckpointError(f"checkpoint {info.path} does not fit "
                              f"{type(model).__name__}: {first[:300]}") from e
    if optimizer is not None or scaler is not None:
        try:  # weights_only: torch's restricted unpickler (tensors, numbers, containers)
            states = torch.load(info.path / OPTIMIZER_FILE, map_location=map_location,
                                weights_only=True)
        except pickle.UnpicklingError as e:
            lines = [line.strip() for line in str(e).splitlines() if line.strip()]
            why = next((line for line in lines if "GLOBAL" in line), lines[0] if lines else "")
            raise CheckpointError(f"checkpoint {info.path}: refused to load {OPTIMIZER_FILE}, "
                                  f"which holds more than optimizer state: {why[:200]}") from None
        for name, obj in (("optimizer", optimizer), ("scaler", scaler)):
            if obj is None:
                continue
            if states.get(name) is None:
                raise CheckpointError(f"checkpoint {info.path} holds no {name} state")
            obj.load_state_dict(states[name])
    return info
