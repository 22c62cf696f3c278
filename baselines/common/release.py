"""The tensors of a release (harness/methods/release.py: the directory a user evaluates):
exporting a training directory's policy, and loading it back to the same bits.

What is left out: a tensor the config rebuilds bit for bit. At export the model is built
from the policy's config twice, from two seeds, the way loading builds it (pretrained
towers read by their id, `Learner.model`'s `loading` False); a trained tensor is left out
only if both builds hold exactly its bytes. A frozen pretrained tower (BiFold's MiniLM
text tower) is left out; a fine-tuned tensor, or a frozen one drawn at random, differs
from one build at least and is stored. release.json records the left-out names and one
SHA-256 over their bytes, so that loading refuses a tower that no longer holds them (the
package or hub files behind its id changed).

Loading builds the model from config.json in the same way, loads the stored tensors and
refuses, in one line, a tensor the model lacks, one it needs that is neither stored nor
recorded as left out, and rebuilt tensors that differ from the recorded digest. Export
then loads what it wrote and compares every tensor with the training checkpoint's before
it replaces `out`, so a release that would not give the checkpoint's bits is never made.

Bytes: the same training directory gives the same release, file for file (safetensors
writes its tensors and header in a fixed order; the JSON is canonical).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import torch
from safetensors.torch import load_file, load_model, save_file

from baselines.common.checkpoint import CONFIG_FILE as POLICY_CONFIG
from baselines.common.checkpoint import FILES as POLICY_FILES
from baselines.common.checkpoint import MODEL_FILE, read_checkpoint
from baselines.common.policy import POLICY_DIR, LearnedPolicy, clear_text_caches
from harness.data.manifest import file_digest
from harness.methods.release import (
    CONFIG_FILE,
    TIMING_FILE,
    TRAINING_FILE,
    WEIGHTS_FILE,
    ReleaseError,
    read_release,
    write_manifest,
)
from harness.util.atomic_files import (
    fsync_file,
    new_file_mode,
    replace_directory,
    temporary_directory,
)


class ReleasableMethod(Protocol):
    """What a release needs of baselines/common/learned.py's `LearnedMethod`, named here
    so that this module does not import the one that imports it."""

    name: str

    def from_checkpoint(self, stored: dict[str, Any]) -> tuple[Any, int]: ...

    def new_model(self, config: Any, context_frames: int, seed: int,
                  loading: bool = False) -> torch.nn.Module: ...

    def _policy(self, model: Any, config: Any, context_frames: int,
                stored: dict[str, Any] | None = None, data_digest: str = "",
                epoch: int = 0) -> LearnedPolicy: ...


# the seeds of the two builds a left-out tensor must match: a tensor drawn at random
# matches at most one of them
REFERENCE_SEEDS = (0, 1)


def _raw(tensor: torch.Tensor) -> torch.Tensor:
    """The tensor's bytes, flat (uint8): equal bytes, not equal values (NaN, -0.0)."""
    return tensor.detach().cpu().contiguous().reshape(-1).view(torch.uint8)


def same_bytes(a: torch.Tensor, b: torch.Tensor) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and torch.equal(_raw(a), _raw(b))


def tensors_digest(tensors: Mapping[str, torch.Tensor]) -> str:
    """One SHA-256 over the names, dtypes, shapes and bytes of `tensors`, in name order."""
    digest = hashlib.sha256()
    for name in sorted(tensors):
        tensor = tensors[name]
        digest.update(f"{name}\0{tensor.dtype}\0{tuple(tensor.shape)}\0".encode())
        digest.update(_raw(tensor).numpy())
    return digest.hexdigest()


def rebuilt_names(method: ReleasableMethod, stored_config: dict,
                  trained: Mapping[str, torch.Tensor]) -> list[str]:
    """The names of `trained` whose bytes the config rebuilds (module docstring)."""
    config, frames = method.from_checkpoint(stored_config)
    builds = [method.new_model(config, frames, seed, loading=False).state_dict()
              for seed in REFERENCE_SEEDS]
    return sorted(name for name, tensor in trained.items()
                  if all(name in build and same_bytes(tensor, build[name]) for build in builds))


def export_release(method: ReleasableMethod, checkpoint: Path, out: Path) -> Path:
    """Write the release of the training directory `checkpoint` to `out` (replacing a
    release there) and return it (module docstring)."""
    policy = checkpoint / POLICY_DIR
    info = read_checkpoint(policy)  # complete, and every file matches its digest
    if not (checkpoint / TRAINING_FILE).is_file():
        raise ReleaseError(f"--checkpoint {checkpoint} has no {TRAINING_FILE}: export the "
                           "directory `harness train` wrote")
    trained = load_file(policy / MODEL_FILE)
    left = rebuilt_names(method, info.config, trained)
    left_set = set(left)
    stored = {name: tensor for name, tensor in trained.items() if name not in left_set}
    meta = {
        "method": method.name, "epoch": info.epoch, "data_digest": info.data_digest,
        "tensors": {"stored": len(stored), "left_out": len(left), "left_out_names": left,
                    "left_out_sha256": tensors_digest({n: trained[n] for n in left})},
        "source": {"model_sha256": file_digest(policy / MODEL_FILE),
                   "model_bytes": (policy / MODEL_FILE).stat().st_size,
                   "policy_bytes": sum((policy / name).stat().st_size
                                       for name in POLICY_FILES)},
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_directory(out.parent, f".{out.name}.partial-")
    try:
        shutil.copyfile(policy / POLICY_CONFIG, tmp / CONFIG_FILE)
        save_file(stored, str(tmp / WEIGHTS_FILE))
        os.chmod(tmp / WEIGHTS_FILE, new_file_mode(tmp))  # safetensors writes 0600
        for name in (TRAINING_FILE, TIMING_FILE):
            if (checkpoint / name).is_file():
                shutil.copyfile(checkpoint / name, tmp / name)
        write_manifest(tmp, meta)
        for path in tmp.iterdir():
            fsync_file(path)
        _check_round_trip(method, tmp, trained, out)
        replace_directory(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _check_round_trip(method: ReleasableMethod, written: Path,
                      trained: Mapping[str, torch.Tensor], out: Path) -> None:
    """The release in `written`, loaded, holds every trained tensor's bytes."""
    state = load_release(method, written).model.state_dict()
    differ = sorted(n for n, t in trained.items() if n not in state or not same_bytes(t, state[n]))
    if differ:
        raise ReleaseError(f"not exported to {out}: loading the release would not give "
                           f"{len(differ)} tensors of the checkpoint ({differ[0]}, ...)")


def _names(names: list[str]) -> str:
    shown = ", ".join(names[:3])
    return shown + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def load_release(method: ReleasableMethod, directory: str | Path) -> LearnedPolicy:
    """The policy of the release at `directory` (module docstring), bit for bit the one
    `LearnedMethod.load` gives from the training directory it was exported from."""
    path = Path(directory)
    meta = read_release(path)
    if meta.get("method") != method.name:
        raise ReleaseError(f"release {path} is of method {meta.get('method')!r}, not "
                           f"{method.name!r}")
    stored_config = json.loads((path / CONFIG_FILE).read_text(encoding="ascii"))
    config, frames = method.from_checkpoint(stored_config)
    tensors = meta["tensors"]
    left = list(tensors["left_out_names"])
    # nothing left out: every tensor is stored, and the model is built as the training
    # directory's load builds it (no pretrained file read only to be overwritten)
    model = method.new_model(config, frames, 0, loading=not left)
    where = f"release {path} does not fit {type(model).__name__}"
    try:
        missing, unexpected = load_model(model, str(path / WEIGHTS_FILE), strict=False)
    except RuntimeError as err:  # a stored tensor of another shape
        raise ReleaseError(f"{where}: {' '.join(str(err).split())[:300]}") from err
    if unexpected:
        raise ReleaseError(f"{where}: it stores {len(unexpected)} tensors the model does not "
                           f"have ({_names(sorted(unexpected))})")
    absent = sorted(set(missing) - set(left))
    if absent:
        raise ReleaseError(f"{where}: {len(absent)} tensors are neither stored nor left out "
                           f"({_names(absent)})")
    extra = sorted(set(left) - set(missing))
    if extra:
        raise ReleaseError(f"{where}: {len(extra)} tensors recorded as left out are stored "
                           f"or not in the model ({_names(extra)})")
    state = model.state_dict()
    if tensors_digest({name: state[name] for name in left}) != tensors["left_out_sha256"]:
        raise ReleaseError(f"release {path}: the {len(left)} tensors its config rebuilds "
                           f"({_names(left)}) are not the ones it was exported with; the "
                           "pretrained weights its config.json names have changed")
    clear_text_caches(model)
    return method._policy(model, config, frames, stored_config, str(meta["data_digest"]),
                          int(meta["epoch"]))
