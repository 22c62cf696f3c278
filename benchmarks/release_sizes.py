"""The size of each release (`harness export`, harness/methods/release.py) against the full
training policy it came from: the README's table of the committed checkpoints.

Why: a release is what the repository keeps of a trained model, so its size is what every
clone pays. It stores the trained tensors and leaves out those its config rebuilds (a
frozen pretrained tower, loaded by its id); the full policy (`harness train`'s
DIR/policy/: every tensor and the optimiser's state) is what it saves against.

Every directory under ROOT (default results/checkpoints) that holds a release.json is a
row, checked against its manifest first. The full policy's bytes are those release.json
recorded at export (`source.policy_bytes`); `--full NAME=DIR` measures the training
directory DIR's policy/ on disk instead, for the release named NAME.

    python benchmarks/release_sizes.py
    python benchmarks/release_sizes.py results/checkpoints --full deng-small=runs/deng/checkpoint
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.methods.release import (
    CONFIG_FILE,
    RELEASE_FILE,
    TIMING_FILE,
    TRAINING_FILE,
    WEIGHTS_FILE,
    read_release,
)

FILES = (WEIGHTS_FILE, CONFIG_FILE, TRAINING_FILE, TIMING_FILE, RELEASE_FILE)
POLICY = "policy"  # baselines/common/policy.py POLICY_DIR, without importing torch


def human(size: int | None, exact: bool) -> str:
    if size is None:
        return "-"
    if exact:
        return str(size)
    for unit, scale in (("MB", 1e6), ("kB", 1e3)):
        if size >= scale:
            return f"{size / scale:.1f} {unit}"
    return f"{size} B"


def releases(root: Path) -> list[Path]:
    return sorted(path.parent for path in root.rglob(RELEASE_FILE))


def full_policy_bytes(training: Path) -> int:
    policy = training / POLICY
    if not policy.is_dir():
        raise SystemExit(f"release_sizes: {training} has no {POLICY}/; give the directory "
                         "`harness train --out` wrote")
    return sum(path.stat().st_size for path in policy.iterdir() if path.is_file())


def row(release: Path, root: Path, full: dict[str, Path], exact: bool) -> str:
    meta = read_release(release)  # every file as its manifest lists it
    sizes = {name: (release / name).stat().st_size if (release / name).is_file() else None
             for name in FILES}
    total = sum(size for size in sizes.values() if size is not None)
    name = release.relative_to(root).as_posix() if release != root else release.name
    if name in full:
        source, where = full_policy_bytes(full[name]), "measured"
    else:
        source, where = (meta.get("source") or {}).get("policy_bytes"), "recorded"
    ratio = f"{source / total:.1f}x" if source else "-"
    tensors = meta["tensors"]
    cells = [name, str(meta.get("method", "?")), *(human(sizes[f], exact) for f in FILES),
             human(total, exact), f"{human(source, exact)} ({where})", ratio,
             f"{tensors['stored']} / {tensors['left_out']}"]
    return "| " + " | ".join(cells) + " |"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", type=Path, default=Path("results/checkpoints"),
                        help="directory searched for releases (default results/checkpoints)")
    parser.add_argument("--full", action="append", default=[], metavar="NAME=DIR",
                        help="measure the full policy of release NAME (its path under ROOT) "
                             "in the training directory DIR")
    parser.add_argument("--bytes", action="store_true", help="exact bytes, not kB / MB")
    args = parser.parse_args(argv)
    full = {}
    for pair in args.full:
        name, sep, directory = pair.partition("=")
        if not sep or not name or not directory:
            parser.error(f"--full takes NAME=DIR, got {pair!r}")
        full[name] = Path(directory)
    found = releases(args.root) if args.root.is_dir() else []
    if not found:
        print(f"release_sizes: no release under {args.root} (harness export writes them)",
              file=sys.stderr)
        return 1
    names = {r.relative_to(args.root).as_posix() if r != args.root else r.name for r in found}
    unknown = sorted(set(full) - names)
    if unknown:
        parser.error(f"--full names {unknown[0]!r}, which is no release under {args.root}; "
                     f"releases: {', '.join(sorted(names))}")
    print("| release | method | " + " | ".join(FILES)
          + " | total | full policy | full / release | tensors stored / left out |")
    print("|---|---|" + "---:|" * (len(FILES) + 3) + "---:|")
    for release in found:
        print(row(release, args.root, full, args.bytes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
