"""Release directories: a trained policy as a user evaluates it, small enough to commit.

`harness train --out DIR` leaves a training directory (DIR/policy/ is the whole
state_dict and the optimiser's state, beside the epochs' checkpoints and the logs).
`harness export --checkpoint DIR --out RELEASE` keeps what evaluation needs:

    config.json            the policy's config, as its checkpoint holds it
    model.safetensors      the trained tensors, less those its config rebuilds bit for bit
                           (a frozen pretrained tower, loaded again by its id)
    training.json          provenance, copied: method, seed, preset, config, dataset
    training_timing.json   copied when the training directory has it
    release.json           written last: format, what was left out, and the SHA-256 of
                           every other file

This module is the harness's side of the format, with no torch: the names, the manifest
and its check, and the dispatch of `harness export` to the method's `Method.export`. The
tensors (what may be left out, and loading them back) are the method's
(baselines/common/release.py). `harness eval` and `harness render` take a release
wherever they take a training directory: the method's `load` tells the two apart.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from harness.data.manifest import file_digest, manifest_problem
from harness.util.jsonvalues import canonical_json

RELEASE_FILE = "release.json"
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"
TRAINING_FILE = "training.json"
TIMING_FILE = "training_timing.json"
FORMAT = "fold-harness-release"
FORMAT_VERSION = 1


class ReleaseError(ValueError):
    """A release directory is missing, torn or of another format; or a checkpoint cannot
    be exported. One line naming the directory and what is wrong."""


def is_release(path: str | Path) -> bool:
    """Whether `path` is a release directory (rather than a training directory or a file)."""
    return (Path(path) / RELEASE_FILE).is_file()


def write_manifest(directory: Path, metadata: dict[str, Any]) -> None:
    """Write release.json into `directory`: `metadata` (JSON data) with the format and the
    SHA-256 of every file already there. Call it last: it is what marks a release whole."""
    files = {path.name: file_digest(path) for path in sorted(directory.iterdir())
             if path.is_file() and path.name != RELEASE_FILE}
    text = canonical_json({**metadata, "format": FORMAT, "format_version": FORMAT_VERSION,
                           "sha256": files})
    (directory / RELEASE_FILE).write_text(text, encoding="ascii")


def read_release(path: str | Path) -> dict[str, Any]:
    """release.json of the release at `path`, after checking its format and that every
    file is there with the bytes it lists, and no other (ReleaseError otherwise)."""
    path = Path(path)
    try:
        meta = json.loads((path / RELEASE_FILE).read_text(encoding="ascii"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ReleaseError(f"no readable release at {path}: {RELEASE_FILE} ({err})") from err
    if not isinstance(meta, dict) or meta.get("format") != FORMAT \
            or not isinstance(meta.get("sha256"), dict):
        raise ReleaseError(f"{path} is not a fold-harness release ({RELEASE_FILE})")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ReleaseError(f"{path} has release format_version "
                           f"{meta.get('format_version')!r}; this reads {FORMAT_VERSION}")
    for name in (CONFIG_FILE, WEIGHTS_FILE, TRAINING_FILE):
        if name not in meta["sha256"]:
            raise ReleaseError(f"incomplete release {path}: {RELEASE_FILE} lists no {name}")
    listed = {**meta["sha256"], RELEASE_FILE: file_digest(path / RELEASE_FILE)}
    problem = manifest_problem(path, listed)
    if problem is not None:
        raise ReleaseError(f"torn release {path}: {problem}")
    return meta


def weights_digest(path: str | Path) -> str:
    """The SHA-256 of a release's weights file, as its manifest lists it (read_release
    checks the file against it whenever the release is loaded)."""
    try:
        meta = json.loads((Path(path) / RELEASE_FILE).read_text(encoding="ascii"))
        return str(meta["sha256"][WEIGHTS_FILE])
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
        raise ReleaseError(f"no readable release at {path}: {RELEASE_FILE} ({err})") from err


def trained_method(checkpoint: Path) -> str:
    """The method a training directory was trained with (its training.json)."""
    path = checkpoint / TRAINING_FILE
    try:
        method = json.loads(path.read_text(encoding="utf-8"))["method"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ReleaseError(f"--checkpoint {checkpoint} is not a finished `harness train` "
                           f"directory: no readable {path} ({err})") from err
    return str(method)


def export_checkpoint(checkpoint: str | Path, out: str | Path,
                      method: str | None = None) -> Path:
    """`harness export`: the release of the training directory `checkpoint`, written to
    `out` by the method it was trained with (`method`, if given, must be that one)."""
    from harness.methods.registry import get_method

    checkpoint, out = Path(checkpoint), Path(out)
    if is_release(checkpoint):
        raise ReleaseError(f"--checkpoint {checkpoint} is already a release; export the "
                           "training directory `harness train` wrote")
    trained = trained_method(checkpoint)
    if method is not None and method != trained:
        raise ReleaseError(f"--method {method!r}, but {checkpoint} was trained with "
                           f"{trained!r}; drop --method or give {trained}")
    if out.resolve() == checkpoint.resolve() or checkpoint.resolve() in out.resolve().parents:
        raise ReleaseError(f"--out {out} is inside --checkpoint {checkpoint}; write the "
                           "release elsewhere")
    if out.exists() and not (out.is_dir() and (is_release(out) or not any(out.iterdir()))):
        raise ReleaseError(f"--out {out} exists and is not a release; give a new or empty "
                           "directory, or a release to replace")
    return get_method(trained).export(checkpoint, out)
