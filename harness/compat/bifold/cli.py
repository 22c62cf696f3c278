"""`harness import-bifold`: the released BiFold bimanual dataset as a demo dataset.

Kept apart from harness/cli.py, which only registers the subcommand (`add_parser`) and
dispatches to `run`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.compat.bifold.layout import ACTION_DIRS, DEPTH_SCALE, PARTITIONS

COMMAND = "import-bifold"


def add_parser(sub: argparse._SubParsersAction) -> None:
    imp = sub.add_parser(COMMAND, help="the BiFold bimanual dataset (its Zenodo release with "
                                       "the VR-Folding zarr) as a demo dataset")
    imp.add_argument("source", type=Path,
                     help="the dataset root: the `folding` directory holding "
                          "vr_folding_dataset.zarr, renders/ and sequential_actions/ "
                          "(or actions/)")
    imp.add_argument("--out", type=Path, required=True, help="dataset directory to write")
    imp.add_argument("--partition", default="train", choices=PARTITIONS,
                     help="the official partition whose actions are the demonstration "
                          "steps (the other's are kept as context steps; default train)")
    imp.add_argument("--actions", default=None, choices=ACTION_DIRS,
                     help="the actions directory (default: sequential_actions when "
                          "present, else actions)")
    imp.add_argument("--depth-scale", type=float, default=DEPTH_SCALE,
                     help=f"depth PNG units per metre (default {DEPTH_SCALE:g}, the "
                          "official bimanual.yaml's)")
    imp.add_argument("--max-episodes", type=int, default=None,
                     help="import only the first N sequences (default: all)")
    imp.add_argument("--overwrite", action="store_true", help="replace a dataset at --out")
    imp.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def run(args: argparse.Namespace) -> None:
    from harness.compat.bifold.importer import import_bifold
    from harness.data import DemoDataset

    if args.out.exists() and not args.overwrite:
        raise ValueError(f"--out {args.out} already exists; remove it or pass --overwrite")
    path = import_bifold(args.source, args.out, partition=args.partition,
                         actions=args.actions, depth_scale=args.depth_scale,
                         max_episodes=args.max_episodes, overwrite=args.overwrite)
    data = DemoDataset(path)
    print(f"{path}: {len(data)} episodes, {len(data.training_steps)} demonstration steps "
          f"of {data.num_steps}; arms {', '.join(data.training_arms())}")
