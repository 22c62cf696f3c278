"""The `harness` command: list, demos, train, export, eval, run.

Every step of `run` is its own subcommand too, so a user can generate demonstrations once,
train once and evaluate many times; each resumes or reuses finished work.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from harness.protocol.metrics import DEFAULT_RATE
from tasks.registry import PAPER_EPISODES_PER_SPLIT as DEFAULT_EPISODES

DEFAULT_CACHE = Path(os.environ.get("FOLD_HARNESS_CACHE", ".cache/fold-harness"))
DEFAULT_DEMOS = 100  # demonstrations per task


def _splits(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def _json_object(text: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"not JSON: {text!r} ({err.msg})") from err
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object, got {text!r}")
    return value


def _common(parser: argparse.ArgumentParser, task_required: bool = True) -> None:
    parser.add_argument("--task", required=task_required,
                        help="task name (see `harness list`), `all` for every unimanual "
                             "task, or `all_bimanual` for every bimanual one")
    parser.add_argument("--preset", default="default",
                        help="simulator preset: default, or tiny for fast CPU smoke runs")
    parser.add_argument("--seed", type=int, default=0, help="first episode seed")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel episode processes (default: one per CPU; with "
                             "--executor ray, one per CPU of the cluster)")
    parser.add_argument("--cache", type=Path, default=DEFAULT_CACHE,
                        help="cache of initial states, oracle references and datasets")
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars")


def _eval_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--method", required=True, help="method name (see `harness list`)")
    parser.add_argument("--split", default="si,usi,ut", type=_splits,
                        help="comma-separated evaluation splits (si, usi, ut)")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                        help=f"episodes per split (default {DEFAULT_EPISODES}, the paper's)")
    parser.add_argument("--rate", default=DEFAULT_RATE,
                        help="rate in the printed row: success_rate (the paper's: every step, "
                             "oracle steps included), method_step_success_rate, "
                             "episode_success_rate")
    parser.add_argument("--out", type=Path, default=None,
                        help="result directory (default: runs/<method>-<task>-<preset>)")
    _method_options(parser)
    parser.add_argument("--fail-fast", action="store_true",
                        help="stop at the first exception the method raises, with its "
                             "traceback (default: record it as a method error and go on)")


def _method_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--method-preset", default=None,
                        help="the method's named config: tiny (tests), small (CPU), paper "
                             "(the published hyper-parameters; a GPU)")
    parser.add_argument("--method-config", type=_json_object, default={},
                        help='method options as JSON over the preset, e.g. '
                             '\'{"pick_offset_m": 0.03}\'')


def _executor_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--executor", default="local",
                        help="where episodes and training run: local (this machine's "
                             "processes, the default) or ray (a Ray cluster, docs/ray.md; "
                             "pip install fold-harness[ray])")
    parser.add_argument("--ray-address", default=None,
                        help="with --executor ray: the cluster to join (default: as "
                             "ray.init() does, RAY_ADDRESS, else the one `ray start` runs on "
                             "this machine, else a new Ray of this machine; auto: a running "
                             "cluster only; local: a new Ray of this machine; HOST:PORT or "
                             "ray://HOST:PORT)")


def _executor(args: argparse.Namespace):
    """The executor of --executor and --ray-address (harness.executors), joined once."""
    from harness.executors import get_executor

    return get_executor(args.executor, args.ray_address)


def _workers(args: argparse.Namespace) -> int:
    """--workers, or the executor's default: this machine's CPUs, or the cluster's."""
    return args.workers if args.workers is not None else _executor(args).default_workers()


def _device(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--device", default="auto", choices=("auto", "cpu", "cuda"),
                        help="where learners train (auto: cuda when available)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="harness", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="tasks, splits and methods")

    demos = sub.add_parser("demos", help="oracle demonstrations of the training split")
    _common(demos)
    demos.add_argument("--episodes", type=int, default=DEFAULT_DEMOS,
                       help="training episodes (per task with --task all)")
    demos.add_argument("--out", type=Path, default=None, help="dataset directory (default: cache)")
    _executor_options(demos)

    train = sub.add_parser("train", help="train a method on demonstrations (one task or all)")
    _common(train, task_required=False)
    train.add_argument("--method", required=True)
    train.add_argument("--dataset", type=Path, default=None,
                       help="a dataset from `harness demos` (default: the cached demos of "
                            "--task, generated if missing)")
    train.add_argument("--episodes", type=int, default=DEFAULT_DEMOS,
                       help="demonstrations per task when --task builds them")
    train.add_argument("--out", type=Path, required=True, help="checkpoint directory")
    _method_options(train)
    _device(train)
    _executor_options(train)

    export = sub.add_parser("export", help="a trained checkpoint as a release: its trained "
                                           "weights and provenance, small enough to commit")
    export.add_argument("--checkpoint", type=Path, required=True,
                        help="the directory `harness train` wrote")
    export.add_argument("--out", type=Path, required=True,
                        help="release directory to write (a release there is replaced)")
    export.add_argument("--method", default=None,
                        help="the method (default: the one its training.json names)")

    ev = sub.add_parser("eval", help="evaluate a method on a task's splits")
    _common(ev)
    _eval_args(ev)
    ev.add_argument("--checkpoint", default=None, help="trained policy directory (a learned "
                    "method needs one), or a state_dict file saved by the method's official "
                    "code, converted into the architecture of --method-preset (default "
                    "paper; docs/<method>.md lists the names)")
    ev.add_argument("--allow-untrained", action="store_true",
                    help="evaluate a learned method without --checkpoint, on its untrained "
                         "weights (smoke tests; the summary says untrained and tables never "
                         "rank it)")
    _executor_options(ev)

    render = sub.add_parser("render", help="a picture of one episode: a PNG strip or a GIF "
                                           "of its steps beside the oracle's")
    _common(render)
    render.add_argument("--method", default="oracle", help="method name (see `harness list`)")
    render.add_argument("--split", default="si", help="split of the episode (train, si, usi, ut)")
    render.add_argument("--checkpoint", default=None, help="trained policy directory, or a "
                        "state_dict file of the method's official code (as harness eval)")
    _method_options(render)
    render.add_argument("--size", type=int, default=224, help="image size in pixels")
    render.add_argument("--format", default=None,
                        help="png (a strip of panels) or gif (a frame per step); default: "
                             "from the --out suffix")
    render.add_argument("--heatmaps", action="store_true",
                        help="add each method step's pick and place heatmaps (methods whose "
                             "policy implements Policy.last_heatmaps)")
    render.add_argument("--out", type=Path, required=True, help="PNG or GIF file to write")

    chart = sub.add_parser("chart", help="bar chart of success per task and split, one bar "
                                         "per run, with 95%% intervals")
    chart.add_argument("paths", nargs="*", type=Path,
                       help="summary.json files or directories (default: results/)")
    chart.add_argument("--rate", default=DEFAULT_RATE, help="the rate of every bar "
                       "(default success_rate, the paper's)")
    chart.add_argument("--ci", default="bootstrap",
                       help="error bars: bootstrap (over episodes, from records.jsonl; the "
                            "default) or wilson (from summary.json alone)")
    chart.add_argument("--out", type=Path, required=True,
                       help="image file to write (png; svg or pdf by suffix)")

    run = sub.add_parser("run", help="demos (cached) + training + evaluation + table row")
    _common(run)
    _eval_args(run)
    run.add_argument("--demos", type=int, default=DEFAULT_DEMOS,
                     help="training demonstrations per task (cached; learners train on them)")
    _device(run)
    _executor_options(run)

    table = sub.add_parser("table", help="results as the paper's Table I (or II-IV): LaTeX, "
                                         "Markdown, CSV")
    table.add_argument("paths", nargs="*", type=Path,
                       help="summary.json files or directories (default: results/)")
    table.add_argument("--format", default="markdown", help="latex, markdown (default) or csv")
    table.add_argument("--rate", default=DEFAULT_RATE, help="the rate of every cell "
                       "(default success_rate, the paper's)")
    table.add_argument("--published", action="store_true",
                       help="add the paper's numbers (SoftGym), labelled published: columns "
                            "in table1/table4, a row group in table2/table3")
    table.add_argument("--ci", nargs="?", const="bootstrap", default=None,
                       help="95%% intervals: bootstrap (over episodes; the default) or wilson")
    table.add_argument("--compare", nargs=2, metavar=("A", "B"), action="append",
                       default=None,
                       help="rows of A - B with a paired bootstrap interval over episodes; "
                            "repeatable; A = all: every learned method but B")
    table.add_argument("--floors", action="store_true",
                       help="show the noop and random rows even without their runs (as ?); "
                            "with runs they always show")
    table.add_argument("--pick", default="newest",
                       help="two runs for one cell: newest (default; the footnotes name the "
                            "run left out) or error")
    table.add_argument("--layout", default="table1",
                       help="table1 (default) or table4; table3 (bimanual runs) or table2 "
                            "(image_metrics.json of benchmarks/image_metrics.py)")
    table.add_argument("--out", type=Path, default=None, help="write the table to a file")
    from harness.report.report_cli import add_parser as add_report_parser
    add_report_parser(sub, DEFAULT_CACHE)
    from harness.compat.softgym.cli import add_parsers as add_softgym_parsers
    add_softgym_parsers(sub)
    from harness.compat.bifold.cli import add_parser as add_bifold_parser
    add_bifold_parser(sub)
    return parser


def _default_out(args: argparse.Namespace) -> Path:
    return args.out or Path("runs") / f"{args.method}-{args.task}-{args.preset}"


def cmd_list() -> None:
    from harness.methods.registry import get_method, list_methods
    from tasks.registry import SPLITS, get_task, list_tasks

    tasks = {name: get_task(name).describe() for name in list_tasks(suite=None)}
    methods = list_methods()
    width = max(len(name) for name in [*tasks, *methods])  # plugins' names included
    cloth_width = max(len(info["cloth"]) for info in tasks.values())
    print("tasks:")
    for name, info in tasks.items():
        print(f"  {name:{width}s} {info['cloth']:{cloth_width}s} {info['steps']} steps; "
              f"seen sub-tasks: {', '.join(info['seen_subtasks'])}; "
              f"unseen: {', '.join(info['unseen_subtasks'])}")
    print("splits: " + ", ".join(SPLITS))
    print("methods:")
    for name in methods:
        print(f"  {name:{width}s} {get_method(name).description}")


def _method_config(args: argparse.Namespace) -> dict:
    """The resolved config of --method-preset and --method-config (harness.methods.config)."""
    from harness.methods.config import resolve_config
    from harness.methods.registry import get_method

    return resolve_config(get_method(args.method), args.method_preset, args.method_config)


def _checkpoint_method_config(args: argparse.Namespace, checkpoint: str | None) -> dict:
    """The method config of an eval or render: a checkpoint directory carries its own (so
    --method-preset and --method-config are refused); official weights in a file fit the
    architecture of --method-preset, `paper` by default; without a checkpoint, the
    resolved --method-preset and --method-config."""
    if checkpoint is None:
        return _method_config(args)
    if Path(checkpoint).is_file():
        from harness.methods.config import resolve_config
        from harness.methods.registry import get_method

        method = get_method(args.method)
        preset = args.method_preset or ("paper" if "paper" in method.presets else None)
        return resolve_config(method, preset, args.method_config)
    if args.method_preset or args.method_config:
        raise ValueError(f"--method-preset and --method-config configure a method to "
                         f"build or train; the checkpoint {checkpoint} carries its own "
                         "config (training.json), so drop them")
    return {}


def _eval_config(args: argparse.Namespace, task: str, out: Path, checkpoint: str | None,
                 method_config: dict):
    from harness.evaluation import EvalConfig

    return EvalConfig(method=args.method, task=task, out=out,
                      splits=args.split, episodes=args.episodes, seed=args.seed,
                      sim_preset=args.preset, checkpoint=checkpoint, workers=_workers(args),
                      method_config=method_config, fail_fast=args.fail_fast,
                      cache_dir=args.cache, progress=not args.no_progress,
                      executor=args.executor, ray_address=args.ray_address,
                      allow_untrained=getattr(args, "allow_untrained", False))


def _task_outs(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """(task, result directory) per evaluated task: a pseudo-task (`--task all`,
    `all_bimanual`) nests one per task."""
    from tasks import PSEUDO_TASKS, expand_tasks

    tasks = expand_tasks(args.task)
    base = _default_out(args)
    if args.task in PSEUDO_TASKS:
        return [(task, base / task) for task in tasks]
    return [(tasks[0], base)]


def cmd_eval(args: argparse.Namespace, checkpoint: str | None,
             method_config: dict | None = None) -> list[tuple[dict, Path]]:
    """Evaluate on one task or on every task (`--task all`): one printed row per task.

    A checkpoint carries its own config; without one the method is built from
    `method_config` (default: --method-preset and --method-config resolved).
    """
    from harness.evaluation import check_config, evaluate
    from harness.report.tables import summary_row, validate_rate

    validate_rate(args.rate)
    if method_config is None:
        method_config = _checkpoint_method_config(args, checkpoint)
    configs = [_eval_config(args, task, out, checkpoint, method_config)
               for task, out in _task_outs(args)]
    check_config(configs[0])  # the tasks' runs differ in task only: refused alike, at once
    summaries = []
    for config in configs:
        out = config.out
        summary = evaluate(config, checked=True)
        for split, stats in summary["splits"].items():
            if stats["diverged_episodes"] or stats["reference_diverged_episodes"]:
                print(f"warning: {config.task} {split}: {stats['diverged_episodes']} episodes "
                      f"diverged (their lost steps count as failures), "
                      f"{stats['reference_diverged_episodes']} oracle references diverged "
                      f"(those episodes are not scored); see {out / 'records.jsonl'}",
                      file=sys.stderr)
        summaries.append((summary, out))
    for summary, _ in summaries:
        print(summary_row(summary, args.rate))
    for _, out in summaries:
        print(f"summary: {out / 'summary.json'}")
    return summaries


def method_error_line(summary: dict, out: Path) -> str | None:
    """The closing line of a run whose method raised, or None when it never did."""
    from harness.evaluation import ERRORS, method_errors

    count = method_errors(summary)
    if not count:
        return None
    episodes = "episode" if count == 1 else "episodes"
    return (f"harness: {count} {episodes} ended in a method error (tracebacks in "
            f"{out / ERRORS})")


def cmd_demos(args: argparse.Namespace) -> Path:
    from harness.demos import DemoConfig, generate_demos

    path = generate_demos(DemoConfig(task=args.task, episodes=args.episodes, seed=args.seed,
                                     sim_preset=args.preset, cache_dir=args.cache,
                                     out=args.out, workers=_workers(args),
                                     progress=not args.no_progress,
                                     executor=args.executor, ray_address=args.ray_address))
    print(f"dataset: {path}")
    return path


def cmd_train(args: argparse.Namespace) -> Path:
    """Train on `--dataset`, or on the (cached) demonstrations of `--task` (one or all)."""
    from harness.data import DemoDataset
    from harness.protocol.records import write_json_atomic
    from harness.protocol.timings import record_training_sitting

    config = _method_config(args)  # a bad key is refused before any demonstration is made
    dataset = args.dataset
    if dataset is None:
        if args.task is None:
            raise ValueError("train needs a dataset: give --dataset DIR, or --task NAME "
                             "(a task, or all) to build or reuse its demonstrations")
        dataset = cmd_demos(argparse.Namespace(**{**vars(args), "out": None}))
    data = DemoDataset(dataset)
    out = Path(args.out)
    started = time.monotonic()
    # the shared trainer here, or in a Ray task on a GPU node (harness/executors)
    _executor(args).train(args.method, Path(dataset), config, out, args.seed, args.device)
    # seconds apart from training.json, whose bytes the same seed reproduces; each
    # sitting (a resume, a reuse of the finished checkpoint) adds its own
    # (harness/protocol/timings.py)
    record_training_sitting(out, time.monotonic() - started, args.device)
    write_json_atomic(out / "training.json", {
        "method": args.method, "seed": args.seed,
        "method_preset": _preset_used(args),
        "config": config, "device": args.device, "dataset": str(dataset),
        "dataset_parameters": data.parameters})
    print(f"checkpoint: {args.out}")
    return args.out


def cmd_export(args: argparse.Namespace) -> Path:
    """The release of a training directory (harness/methods/release.py)."""
    from harness.methods.release import export_checkpoint

    out = export_checkpoint(args.checkpoint, args.out, args.method)
    print(f"release: {out}")
    return out


def _preset_used(args: argparse.Namespace) -> str | None:
    """The preset the config was resolved from: --method-preset, or the method's default
    (None only for a method without presets); provenance names what was used."""
    from harness.methods.registry import get_method

    return args.method_preset or get_method(args.method).default_preset


def cmd_render(args: argparse.Namespace) -> Path:
    """One episode of --method beside the oracle's reference (harness.report.render_rollout)."""
    from harness.report.pictures import format_of
    from harness.report.render_rollout import RenderRequest, render_episode

    config = _checkpoint_method_config(args, args.checkpoint)
    rendered = render_episode(RenderRequest(
        task=args.task, split=args.split, seed=args.seed, out=args.out, method=args.method,
        checkpoint=args.checkpoint, method_config=config, sim_preset=args.preset,
        size=args.size, cache_dir=args.cache, fmt=format_of(args.out, args.format),
        heatmaps=args.heatmaps))
    runs = {"the oracle reference": rendered.reference, "the episode": rendered.result}
    for who, run in runs.items():
        if run.diverged:
            print(f"warning: {who} diverged: {run.diverged}", file=sys.stderr)
    if rendered.result.method_error is not None:
        error = rendered.result.method_error
        print(f"warning: {args.method} raised {error.type}: {error.message}", file=sys.stderr)
    if args.heatmaps and not any(s.heatmaps for s in rendered.picture.steps):
        print(f"warning: {args.method}'s last_heatmaps() gave no heatmaps at any step",
              file=sys.stderr)
    print(f"picture: {rendered.path}")
    return rendered.path


def cmd_run(args: argparse.Namespace) -> list[tuple[dict, Path]]:
    """Demonstrations (cached) + training (learners) + evaluation, one row per task.

    With `--task all` the method trains once on every task's demonstrations and the one
    checkpoint is evaluated on every task, as Deng et al. and BiFold do.
    """
    from harness.evaluation import LOCK
    from harness.methods.registry import get_method
    from harness.util.locks import exclusive_lock
    from harness.util.paths import writable_directory

    method = get_method(args.method)
    _method_config(args)  # a bad preset or key is refused before any work
    _check_run_args(args)
    out = writable_directory(_default_out(args), "--out")
    with exclusive_lock(out / LOCK, str(out)):  # the checkpoint is written there too
        demo_args = argparse.Namespace(**{**vars(args), "episodes": args.demos, "out": None})
        dataset = cmd_demos(demo_args)
        if not method.needs_training:
            return cmd_eval(args, None)
        train_args = argparse.Namespace(**{**vars(args), "dataset": dataset,
                                           "out": out / "checkpoint"})
        checkpoint = str(cmd_train(train_args))
        return cmd_eval(args, checkpoint, method_config={})


def _check_run_args(args: argparse.Namespace) -> None:
    """`harness run`'s counts, splits, seed and rate, refused in one line before its --out
    or any demonstration is made (each would otherwise fail later, under another name)."""
    from harness.demos import MAX_DEMOS
    from harness.evaluation import MAX_EPISODES, validate_splits
    from harness.report.tables import validate_rate
    from harness.util.counts import require_at_most, require_positive, require_seed

    require_positive(demos=args.demos, episodes=args.episodes)
    require_at_most(MAX_DEMOS, demos=args.demos)
    require_at_most(MAX_EPISODES, episodes=args.episodes)
    require_seed(args.seed)
    validate_splits(args.split)
    validate_rate(args.rate)
    if args.workers is not None:
        require_positive(workers=args.workers)


def _stdout_closed() -> int:
    """`harness list | head`: the reader left; end quietly, as other Unix tools do."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())  # the interpreter's final flush goes nowhere
    return 1


def _records_in(out: Path) -> int:
    """The finished episodes of a result directory: its complete record lines."""
    from harness.evaluation import RECORDS

    try:
        return (out / RECORDS).read_bytes().count(b"\n")
    except OSError:  # none yet
        return 0


def _episodes_kept(args: argparse.Namespace) -> str:
    """The records of every result directory of the command (one per task with `all`)."""
    outs = [out for _, out in _task_outs(args)]
    count = sum(_records_in(out) for out in outs)
    episodes = "episode" if count == 1 else "episodes"
    return (f"{count} {episodes} recorded in {_default_out(args)}; rerun the same command "
            "to resume")


def _dataset_missing(args: argparse.Namespace, episodes: int, out: Path | None) -> bool:
    """Whether the demonstrations a command makes first are still unfinished (where
    harness.demos.generate_demos puts them)."""
    from harness.data import dataset_path_for
    from harness.demos import DemoConfig

    parameters = DemoConfig(task=args.task, episodes=episodes, seed=args.seed,
                            sim_preset=args.preset, cache_dir=args.cache).parameters()
    return not (out or dataset_path_for(args.cache / "datasets", parameters)).exists()


_DATASET_LOST = ("nothing of the unfinished dataset is kept; rerun the same command to make "
                 "it again")


def _training_kept(checkpoint: Path) -> str:
    """What the shared trainer keeps: a checkpoint after every epoch, resumed by a rerun
    (baselines/common/trainer.py)."""
    state = checkpoint / "checkpoints" / "last" / "state.json"
    try:
        epoch = json.loads(state.read_text(encoding="utf-8"))["epoch"]
    except (OSError, ValueError, KeyError, TypeError):
        return "no training epoch had finished; rerun the same command to start again"
    return (f"training is saved after epoch {epoch} in {checkpoint}; rerun the same command "
            "to resume")


def _kept_after_interrupt(args: argparse.Namespace) -> str | None:
    """What an interrupted command keeps, for its one line; None: nothing to say."""
    from harness.methods.registry import get_method

    if args.command == "eval":
        return _episodes_kept(args)
    if args.command == "demos":
        return _DATASET_LOST if _dataset_missing(args, args.episodes, args.out) else None
    if args.command == "train":
        if args.dataset is None and _dataset_missing(args, args.episodes, None):
            return _DATASET_LOST
        return _training_kept(Path(args.out))
    if args.command == "run":  # demonstrations, then training (learners), then episodes
        checkpoint = _default_out(args) / "checkpoint"
        if any(_records_in(out) for _, out in _task_outs(args)):
            return _episodes_kept(args)
        if _dataset_missing(args, args.demos, None):
            return _DATASET_LOST
        if (get_method(args.method).needs_training
                and not (checkpoint / "training.json").exists()):  # written when it ends
            return _training_kept(checkpoint)
        return _episodes_kept(args)
    return None


def _interrupted_line(args: argparse.Namespace) -> str:
    """The one line of a command ended by Ctrl-C or SIGTERM: what is kept, how to go on."""
    try:
        kept = _kept_after_interrupt(args)
    except Exception:  # the line itself must not fail: then say only what is sure
        kept = None
    return "harness: interrupted" + (f"; {kept}" if kept else "")


def main(argv: list[str] | None = None) -> int:
    from harness.interrupts import (
        close_progress_bars,
        exit_status,
        signals_raise,
        stop_children,
    )

    args = build_parser().parse_args(argv)
    evaluated: list[tuple[dict, Path]] = []
    try:
        from harness.data import DatasetError
        from harness.util.progress import progress_hidden

        with signals_raise(), progress_hidden(getattr(args, "no_progress", False)):
            if args.command in ("train", "eval", "run", "render") and args.method:
                from harness.methods.extras import check_learning_extra
                check_learning_extra(args.method)
            if args.command == "list":
                cmd_list()
            elif args.command == "demos":
                cmd_demos(args)
            elif args.command == "train":
                cmd_train(args)
            elif args.command == "export":
                cmd_export(args)
            elif args.command == "eval":
                evaluated = cmd_eval(args, args.checkpoint)
            elif args.command == "render":
                cmd_render(args)
            elif args.command == "run":
                evaluated = cmd_run(args)
            elif args.command == "table":
                from harness.report.table_cli import cmd_table
                cmd_table(args)
            elif args.command == "chart":
                from harness.report.charts import cmd_chart
                cmd_chart(args)
            elif args.command == "report":
                from harness.report.report_cli import cmd_report
                cmd_report(args, argv)
            elif args.command in ("export-softgym", "import-softgym"):
                from harness.compat.softgym.cli import run as run_softgym
                run_softgym(args)
            elif args.command == "import-bifold":
                from harness.compat.bifold.cli import run as run_bifold
                run_bifold(args)
        sys.stdout.flush()
    except KeyboardInterrupt as interrupt:  # Ctrl-C or SIGTERM (harness/interrupts.py)
        stop_children()
        close_progress_bars()
        print(_interrupted_line(args), file=sys.stderr)
        return exit_status(interrupt)
    except BrokenPipeError:
        return _stdout_closed()
    except (ValueError, DatasetError) as err:
        print(f"harness: error: {err}", file=sys.stderr)
        return 2
    except ImportError as err:  # a learned method's extra not installed: one line, no traceback
        from harness.methods.extras import learning_extra_line, missing_learning_module

        if (module := missing_learning_module(err)) is None:
            raise
        name = getattr(args, "method", None) or "?"  # export's is optional
        print(f"harness: error: {learning_extra_line(name, module)}", file=sys.stderr)
        return 2
    except OSError as err:  # the environment (disk, permissions), not a bug: one line
        where = f"{err.filename}: " if err.filename else ""
        print(f"harness: error: {where}{err.strerror or err}", file=sys.stderr)
        return 2
    lines = [line for summary, out in evaluated
             if (line := method_error_line(summary, out)) is not None]
    for line in lines:
        print(line, file=sys.stderr)
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())


