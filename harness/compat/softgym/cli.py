"""`harness export-softgym` and `harness import-softgym`: Deng et al.'s `All_{n}.pkl`.

Kept apart from harness/cli.py, which only registers the two subcommands (`add_parsers`)
and dispatches to `run`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

COMMANDS = ("export-softgym", "import-softgym")


def add_parsers(sub: argparse._SubParsersAction) -> None:
    export = sub.add_parser("export-softgym", help="a demo dataset as Deng et al.'s "
                                                   "All_{n}.pkl (their trainer's input)")
    export.add_argument("--dataset", type=Path, required=True, help="a `harness demos` dataset")
    export.add_argument("--out", type=Path, required=True, help="pickle to write, e.g. "
                                                                "All_100.pkl")
    export.add_argument("--with-done", action="store_true",
                        help="add their done samples (create_dataset.py --with_done)")
    export.add_argument("--no-rgb", action="store_true", help="leave out rgbs (depth only)")
    export.add_argument("--n-demos", type=int, default=None,
                        help="at most this many episodes per task (default: all)")
    imp = sub.add_parser("import-softgym", help="Deng et al.'s All_{n}.pkl as a demo dataset")
    imp.add_argument("--pkl", type=Path, required=True, help="an All_{n}.pkl")
    imp.add_argument("--out", type=Path, required=True, help="dataset directory to write")
    imp.add_argument("--task", default="softgym", help="task name of the imported episodes")


def run(args: argparse.Namespace) -> None:
    from harness.compat.softgym.deng_dataset import export_deng, import_deng, write_deng_pickle
    from harness.data import DemoDataset

    if args.command == "export-softgym":
        if args.n_demos is not None and args.n_demos < 1:
            raise ValueError(f"--n-demos must be >= 1, got {args.n_demos}")
        data = export_deng(DemoDataset(args.dataset), with_done=args.with_done,
                           use_rgb=not args.no_rgb, n_demos=args.n_demos)
        write_deng_pickle(data, args.out)
        print(f"{args.out}: {len(data['instruction'])} samples")
    else:
        path = import_deng(args.pkl, args.out, task=args.task)
        print(f"{path}: {len(DemoDataset(path))} episodes")
