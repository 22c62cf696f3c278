"""Weights trained with a method's official code, renamed into our model.

The official code of each method saves a torch `state_dict` under its own module names.
A method's `official.py` (baselines/bifold/official.py, ...) says how those names become
ours as `OfficialNames`: ordered regular-expression rules, official names it drops on
purpose (and why), and per-tensor transforms where a layout differs. `convert_state_dict`
applies them and checks the result against our model key by key and shape by shape, so
a file from another method, another preset or another version of the official code is
refused in one line that names the first key that does not fit, before any weight is
copied. docs/<method>.md lists each method's mapping (`mapping_rows` prints it).

Written by hand: the checks and messages are the point, and no library maps between two
unrelated module trees (safetensors and torch load a state dict; they do not rename one).
"""

from __future__ import annotations

import os
import pickle
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn

__all__ = ["OfficialNames", "OfficialWeightsError", "convert_state_dict", "mapping_rows",
           "read_state_dict"]

# keys under which training scripts commonly nest the weights in the file they save
WRAPPERS = ("state_dict", "model_state_dict", "model")


class OfficialWeightsError(ValueError):
    """An official weights file that cannot become our model's weights; the message is one
    line naming the file and the first key (or the file's layout) that does not fit."""


@dataclass(frozen=True)
class OfficialNames:
    """How one method's official parameter names map to ours.

    rules: (pattern, replacement) pairs; the first pattern that matches an official name
    in full gives our name by `re.sub` (groups as \\1, \\2, ...).
    ignored: (pattern, why) pairs: official names with no counterpart in our model on
    purpose (a head the method never uses, a buffer we recompute); dropped, not refused.
    ours_only: (pattern, why) pairs: our names the official file does not hold on purpose
    (a frozen tower loaded from the hub); they keep the values the model was built with.
    transforms: (pattern, function) pairs applied to the tensor of the first matching OUR
    name, where the official layout differs (a transposed or reshaped tensor).
    prefixes: leading module names stripped from every official key first (a wrapper's
    "module." from DataParallel, a Lightning module's attribute name).
    expand: a function of the (stripped) official state_dict giving the one the rules
    read, where one official tensor holds several of ours or several official tensors
    one of ours (a fused q/k/v projection, tokens kept apart); None reads it as it is.
    Its new names are what the messages then name.
    """

    rules: tuple[tuple[str, str], ...]
    ignored: tuple[tuple[str, str], ...] = ()
    ours_only: tuple[tuple[str, str], ...] = ()
    transforms: tuple[tuple[str, Callable[[torch.Tensor], torch.Tensor]], ...] = ()
    prefixes: tuple[str, ...] = ()
    expand: Callable[[dict[str, torch.Tensor]], dict[str, torch.Tensor]] | None = None

    def strip(self, name: str) -> str:
        for prefix in self.prefixes:
            if name.startswith(prefix):
                return name[len(prefix):]
        return name

    def ours(self, official: str) -> str | None:
        """Our name for an official one; None where no rule matches."""
        for pattern, replacement in self.rules:
            if re.fullmatch(pattern, official):
                return re.sub(f"^(?:{pattern})$", replacement, official)
        return None

    def dropped(self, official: str) -> bool:
        return any(re.fullmatch(pattern, official) for pattern, _ in self.ignored)

    def kept_ours(self, name: str) -> bool:
        return any(re.fullmatch(pattern, name) for pattern, _ in self.ours_only)

    def transform(self, name: str, tensor: torch.Tensor) -> torch.Tensor:
        for pattern, function in self.transforms:
            if re.fullmatch(pattern, name):
                return function(tensor)
        return tensor


def _numpy_globals() -> list:
    """numpy's array pickling, allowed in torch's restricted unpickler: training scripts
    save numpy's random state beside the weights (BiFold's `Trainer.save_model` does), and
    an array is data (its reconstruction function, ndarray, dtype and the dtype classes of
    plain numbers), not code."""
    import numpy as np

    try:
        from numpy._core.multiarray import _reconstruct
    except ImportError:  # numpy 1
        from numpy.core.multiarray import _reconstruct
    kinds = (np.bool_, np.uint8, np.uint16, np.uint32, np.uint64, np.int8, np.int16,
             np.int32, np.int64, np.float16, np.float32, np.float64)
    return [_reconstruct, np.ndarray, np.dtype, *(type(np.dtype(k)) for k in kinds)]


def read_state_dict(path: str | os.PathLike) -> dict[str, torch.Tensor]:
    """The tensors of an official weights file: safetensors, or a `torch.save` pickle read
    with torch's restricted unpickler (tensors, numbers, containers, numpy arrays; nothing
    in the file runs), unwrapped from a {"state_dict": ...}-style dictionary where the script nested
    it. Non-tensor entries (an epoch, a config) are left out."""
    file = Path(path)
    if not file.is_file():
        raise OfficialWeightsError(f"no weights file at {file}")
    if file.suffix == ".safetensors":
        from safetensors.torch import load_file

        return dict(load_file(str(file), device="cpu"))
    try:
        with torch.serialization.safe_globals(_numpy_globals()):
            loaded = torch.load(file, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        lines = [line.strip() for line in str(e).splitlines() if line.strip()]
        why = next((line for line in lines if "GLOBAL" in line), None)
        if why is None:  # not a pickle torch can read at all (the line after the preamble)
            detail = next((line for line in lines[1:] if "WeightsUnpickler" not in line
                           and "Check the documentation" not in line), "")
            raise OfficialWeightsError(f"{file} is not a torch weights file: "
                                       f"{detail[:200]}") from None
        raise OfficialWeightsError(f"{file}: refused, it holds more than weights (torch's "
                                   f"weights_only loader): {why[:200]}") from None
    except (RuntimeError, EOFError, OSError) as e:
        raise OfficialWeightsError(f"{file} is not a torch weights file: "
                                   f"{' '.join(str(e).split())[:200]}") from None
    for key in WRAPPERS:
        if isinstance(loaded, Mapping) and isinstance(loaded.get(key), Mapping):
            loaded = loaded[key]
            break
    if not isinstance(loaded, Mapping):
        raise OfficialWeightsError(f"{file} holds a {type(loaded).__name__}, not a state_dict")
    tensors = {str(k): v for k, v in loaded.items() if isinstance(v, torch.Tensor)}
    if not tensors:
        raise OfficialWeightsError(f"{file} holds no tensors")
    return tensors


def convert_state_dict(official: Mapping[str, torch.Tensor], names: OfficialNames,
                       model: nn.Module, source: str = "the official weights"
                       ) -> dict[str, torch.Tensor]:
    """Our model's state_dict from the official one: every official key mapped or
    deliberately dropped, every key of ours filled (or deliberately kept), every shape
    equal. Anything else is an OfficialWeightsError naming the key; `source` names the
    file in the message."""
    ours = model.state_dict()
    converted: dict[str, torch.Tensor] = {}
    origin: dict[str, str] = {}
    if names.expand is not None:
        official = names.expand({names.strip(raw): t for raw, t in official.items()})
    for raw, tensor in official.items():
        name = names.strip(raw)
        if names.dropped(name):
            continue
        target = names.ours(name)
        if target is None or target not in ours:
            raise OfficialWeightsError(f"{source}: unexpected key {raw!r} (no parameter of "
                                       f"{type(model).__name__} takes it)")
        if target in converted:
            raise OfficialWeightsError(f"{source}: keys {origin[target]!r} and {raw!r} both "
                                       f"map to {target!r}")
        value = names.transform(target, tensor)
        if tuple(value.shape) != tuple(ours[target].shape):
            raise OfficialWeightsError(
                f"{source}: key {raw!r} has shape {tuple(tensor.shape)}, "
                f"{type(model).__name__}.{target} needs {tuple(ours[target].shape)} "
                "(another preset's or method's weights?)")
        converted[target] = value.to(ours[target].dtype)
        origin[target] = raw
    for name, tensor in ours.items():
        if name not in converted:
            if not names.kept_ours(name):
                raise OfficialWeightsError(f"{source}: missing key for {name!r} "
                                           f"({type(model).__name__} needs it)")
            converted[name] = tensor
    return converted


def mapping_rows(names: OfficialNames, model: nn.Module,
                 official: Mapping[str, torch.Tensor]) -> list[tuple[str, str]]:
    """(official name, our name) for every key of `official` that maps: the rows of the
    mapping table in docs/<method>.md."""
    rows = []
    if names.expand is not None:
        official = names.expand({names.strip(raw): t for raw, t in official.items()})
    for raw in official:
        name = names.strip(raw)
        if not names.dropped(name):
            rows.append((raw, names.ours(name) or "?"))
    return rows
