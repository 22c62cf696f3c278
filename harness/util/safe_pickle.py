"""Loading pickles that come from outside the harness, without running their code.

Why not plain `pickle.load`: a pickle is a program. Its GLOBAL opcodes name any importable
callable (`os.system`, `subprocess.Popen`, `builtins.exec`) and its REDUCE opcodes call
it, so loading a crafted file runs whatever it asks for. The files read here (Deng et
al.'s `All_{n}.pkl`, SoftGym's cached initial states) are downloaded or passed on the
command line, so they are untrusted input.

What is admitted: `find_class` (Python's documented hook, see "Restricting Globals" in the
`pickle` docs) resolves only the globals these formats are made of:
- NumPy arrays, dtypes and scalars: `numpy.ndarray`, `numpy.dtype`, and the `_reconstruct`,
  `scalar` and (protocol 5) `_frombuffer` helpers, under both `numpy.core` (NumPy 1
  writes it) and `numpy._core` (NumPy 2), each resolved in the NumPy that is installed;
- built-in containers: `set`, `frozenset`, `bytearray` (dicts, lists, tuples, strings,
  bytes and numbers need no global), and `_codecs.encode`, by which protocols 0 to 2 spell
  `bytes`.
Everything else is refused when the unpickler meets its name, before any call is made.
Object arrays hold their items as nested pickled values, which pass through the same check.
This bounds what runs, not how much memory a file may ask for.

Out of scope: the multiprocessing pipes between the harness's own processes (episode
servers, sim isolation) carry pickles that the harness itself wrote; they stay trusted.
Checkpoints load weights through safetensors and optimizer state through
`torch.load(weights_only=True)`, torch's own restricted unpickler.
"""

from __future__ import annotations

import importlib
import io
import pickle
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ALLOWED", "PickleRefused", "load", "loads"]

_NUMPY_PRIVATE = ("numpy.core.", "numpy._core.")
# the installed NumPy's name for its private package (numpy.core became numpy._core in 2.0)
_NUMPY_CORE = "numpy._core." if int(np.__version__.split(".")[0]) >= 2 else "numpy.core."

ALLOWED: frozenset[tuple[str, str]] = frozenset({
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    *((prefix + "multiarray", name) for prefix in _NUMPY_PRIVATE
      for name in ("_reconstruct", "scalar")),
    *((prefix + "numeric", "_frombuffer") for prefix in _NUMPY_PRIVATE),
    ("builtins", "set"),
    ("builtins", "frozenset"),
    ("builtins", "bytearray"),
    ("_codecs", "encode"),
})
ADMITS = "numpy arrays, dtypes and built-in containers"


class PickleRefused(pickle.UnpicklingError, ValueError):
    """A pickle that asks for a global outside `ALLOWED`, or a file that is no pickle; the
    message is one line. A ValueError, so the CLI prints it as `harness: error: ...`."""


class _Disallowed(Exception):
    """Raised inside the unpickler; `loads` turns it into PickleRefused with the file name."""


class _Unpickler(pickle.Unpickler):
    """`pickle.Unpickler` whose globals are only those in `ALLOWED`."""

    def find_class(self, module: str, name: str) -> Any:
        module = "builtins" if module == "__builtin__" else module  # protocols 0-2
        if (module, name) not in ALLOWED:
            raise _Disallowed(f"{module}.{name}")
        if module.startswith(_NUMPY_PRIVATE):
            module = _NUMPY_CORE + module.split(".", 2)[2]
        return getattr(importlib.import_module(module), name)


def loads(data: bytes, where: str = "pickle", holds: str = "the file") -> Any:
    """The object of pickle `data`, admitting only `ALLOWED` globals. `where` names the
    source in errors and `holds` says what it should be ("a Deng/SoftGym dataset")."""
    try:
        return _Unpickler(io.BytesIO(data)).load()
    except _Disallowed as err:
        raise PickleRefused(f"{where}: refused to load pickle: it asks for {err}, which "
                            f"{holds} never holds (allowed: {ADMITS})") from None
    except EOFError:
        reason = "the file is empty" if not data else "it ends before the pickle does"
    except Exception as err:  # any malformed input is one line, not a traceback
        reason = " ".join(str(err).split())[:200] or type(err).__name__
        if not data.startswith(pickle.PROTO):  # text, most likely: say what it starts with
            reason = f"it starts with {data[:16]!r}, not a pickle's header"
    raise PickleRefused(f"{where}: not a readable pickle ({reason}); expected {holds}")


def load(path: str | Path, holds: str = "the file") -> Any:
    """The object of the pickle at `path` (see `loads`); OSError if it cannot be read."""
    return loads(Path(path).read_bytes(), str(path), holds)
