"""A small, generic training loop shared by the learned methods.

    result = train(model, loss_fn, train_ds, val_ds, method_config, out_dir,
                   data_digest=dataset_digest, run=TrainingRun(seed=0, device="cpu"),
                   model_config=asdict(method_config))

`method_config` is the method's own config, a `TrainingOptions` (baselines/common/
options.py): the trainer reads its training fields, and `TrainingRun` says how this run
executes.

The method supplies the model, the datasets and `loss_fn(model, batch) -> scalar loss`
(the forward pass and the loss live with the method; the loop only moves batches to the
device and steps AdamW). What the loop guarantees:

* Seeded: `seed_everything` seeds python, numpy and torch; the caller seeds before building
  the model (its initial weights are the caller's). Every epoch then reseeds all of them,
  and the DataLoader's shuffle generator, from (seed, epoch), so an epoch's batches and
  dropout masks depend on nothing that came before it. That is what makes a resumed run
  identical to an uninterrupted one without storing RNG states.
* Deterministic on CPU: `torch.use_deterministic_algorithms(True, warn_only=True)` for the
  duration of the run (restored afterwards). On CUDA runs are seeded but not bitwise
  reproducible (cuDNN/cuBLAS kernels), and use mixed precision when `amp` is set: bfloat16
  autocast where the GPU supports it (no loss scaling needed), else float16 with a
  GradScaler whose state is checkpointed.
* A checkpoint after every epoch in `out_dir/checkpoints/last` (baselines/common/
  checkpoint.py), holding config = {"trainer": the options' trainer fields and the
  TrainingRun, "model": model_config}, the
  data digest, and the per-epoch loss history. `resume=True` continues from it and refuses,
  in one line, a checkpoint of another data digest or configuration.
* Logs: `out_dir/log.csv` (epoch, step, train_loss, val_loss): a row every `log_every`
  steps with the mean training loss since the last row (val_loss empty), and, as the last
  row of every epoch, its summary: the epoch's sample-weighted mean training loss and the
  validation loss (empty without a validation set). Steps count batches from 1 over the
  whole run, so step = epoch * steps_per_epoch at an epoch's end. TensorBoard scalars
  under `out_dir/tb` when tensorboard is installed. A tqdm progress bar per epoch on stderr.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import random
import signal
import sys
from collections.abc import Callable, Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset
from tqdm import tqdm

from baselines.common.checkpoint import (
    CheckpointError,
    load_checkpoint,
    read_checkpoint,
    save_checkpoint,
)
from baselines.common.options import TrainingOptions
from harness.util.jsonvalues import differing_keys, jsonable, parameters_digest
from harness.util.progress import progress_enabled

__all__ = ["LOG_COLUMNS", "TrainResult", "TrainingError", "TrainingRun", "seed_everything",
           "to_device", "train", "train_method"]

LOG_COLUMNS = ("epoch", "step", "train_loss", "val_loss")
# trainer config fields that may change between a checkpoint and its resumption: more
# epochs is what resuming is for; the others change how, not what, is computed (another
# device resumes correctly, though not bit for bit).
RESUMABLE_CHANGES = frozenset({"epochs", "device", "num_workers", "progress"})

LossFn = Callable[[torch.nn.Module, Any], torch.Tensor]


class TrainingError(RuntimeError, ValueError):
    """Training cannot start or continue (bad resume, non-finite loss); one line (a
    ValueError too, which the command line prints as that one line)."""


@dataclass(frozen=True)
class TrainingRun:
    """How this run executes, beside the method's `TrainingOptions` (what it trains):
    seed (see the module docstring), device ("cpu", "cuda" or "auto": CUDA when
    available), amp (mixed precision, used on CUDA only), log_every (steps per
    CSV/TensorBoard row), progress (the tqdm bar) and keep_epoch_checkpoints (also keep
    `checkpoints/epoch-N` for every epoch). The defaults are what `harness train` uses.
    """

    seed: int = 0
    device: str = "auto"
    amp: bool = True
    log_every: int = 20
    progress: bool = True
    keep_epoch_checkpoints: bool = False

    def __post_init__(self) -> None:
        if self.device not in ("cpu", "cuda", "auto"):
            raise ValueError(f"device must be 'cpu', 'cuda' or 'auto' (got {self.device!r})")
        if self.log_every < 1:
            raise ValueError(f"log_every must be at least 1 (got {self.log_every})")


def trainer_config(options: TrainingOptions, run: TrainingRun) -> dict[str, Any]:
    """The checkpoint's "trainer" config: the options the trainer reads and the run's."""
    return jsonable({**options.trainer_options(), **asdict(run)}, "trainer config")


@dataclass(frozen=True)
class TrainResult:
    """Where the run left its files, and the loss of every epoch so far (1-based epochs;
    a resumed run includes the epochs before the resume, from the checkpoint)."""

    out_dir: Path
    checkpoint: Path
    epochs_completed: int
    train_losses: list[float]
    val_losses: list[float | None]
    resumed_from: int | None = None
    history: list[dict[str, Any]] = field(default_factory=list, repr=False)


def seed_everything(seed: int) -> None:
    """Seed python's `random`, numpy's global RNG and torch (CPU and every CUDA device)."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def _epoch_seed(seed: int, epoch: int) -> int:
    """A 63-bit seed for `epoch` (1-based) of a run seeded with `seed`."""
    words = np.random.SeedSequence([seed, epoch]).generate_state(2, dtype=np.uint32)
    return (int(words[0]) << 31) ^ int(words[1])


def _worker_init(worker_id: int) -> None:
    """Seed numpy and random in a DataLoader worker from the seed torch gave it (torch's
    documented recipe), so augmentation inside workers is reproducible.

    A worker also ignores Ctrl-C and SIGTERM sent to the whole process group: the training
    process handles them (harness/interrupts.py) and ends its workers, which also end when
    it dies; a worker killed by the signal first made torch raise a RuntimeError over the
    interrupt's one line."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    seed = torch.initial_seed() % 2**32
    np.random.seed(seed)
    random.seed(seed)


def to_device(batch: Any, device: torch.device) -> Any:
    """`batch` with every tensor (in nested dicts, lists, tuples) moved to `device`."""
    if isinstance(batch, torch.Tensor):
        return batch.to(device, non_blocking=True)
    if isinstance(batch, Mapping):
        return {k: to_device(v, device) for k, v in batch.items()}
    if isinstance(batch, tuple) and hasattr(batch, "_fields"):
        return type(batch)(*(to_device(v, device) for v in batch))
    if isinstance(batch, (list, tuple)):
        return type(batch)(to_device(v, device) for v in batch)
    return batch


def _batch_size(batch: Any) -> int:
    """The leading size of the first tensor in `batch` (for loss means over samples)."""
    if isinstance(batch, torch.Tensor):
        return int(batch.shape[0]) if batch.ndim else 1
    values = list(batch.values()) if isinstance(batch, Mapping) else batch
    if isinstance(values, (list, tuple)):
        for v in values:
            n = _batch_size(v)
            if n:
                return n
    return 0


def _resolve_device(name: str) -> torch.device:
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise TrainingError("TrainingRun.device is 'cuda' but torch sees no CUDA device")
    return torch.device(name)


@contextlib.contextmanager
def _deterministic(enabled: bool) -> Iterator[None]:
    """Deterministic algorithms for the block (warn-only, so an op without a deterministic
    CPU kernel warns instead of failing), restoring the caller's setting afterwards."""
    before = (torch.are_deterministic_algorithms_enabled(),
              torch.is_deterministic_algorithms_warn_only_enabled())
    if enabled:
        torch.use_deterministic_algorithms(True, warn_only=True)
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(before[0], warn_only=before[1])


class _Logger:
    """log.csv (always) and TensorBoard (if installed), truncated/purged to `epoch` on
    resume so a resumed run's log reads exactly like an uninterrupted one."""

    def __init__(self, out_dir: Path, resume_epoch: int, resume_step: int) -> None:
        self.path = out_dir / "log.csv"
        rows: list[list[str]] = []
        if resume_epoch and self.path.exists():
            with open(self.path, newline="") as handle:
                for row in list(csv.reader(handle))[1:]:
                    with contextlib.suppress(ValueError, IndexError):
                        if len(row) == len(LOG_COLUMNS) and int(row[0]) <= resume_epoch:
                            rows.append(row)
        self._handle = open(self.path, "w", newline="")  # noqa: SIM115 (closed in close())
        self._csv = csv.writer(self._handle)
        self._csv.writerow(LOG_COLUMNS)
        self._csv.writerows(rows)
        self._handle.flush()
        self.tb = None
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            print("note: tensorboard is not installed; losses go to log.csv only",
                  file=sys.stderr)
        else:
            # Purge what a killed run logged after the checkpoint's last step.
            self.tb = SummaryWriter(str(out_dir / "tb"),
                                    purge_step=resume_step + 1 if resume_epoch else None)

    def step_row(self, epoch: int, step: int, train_loss: float) -> None:
        """The mean training loss of the steps since the previous row."""
        self._write([epoch, step, repr(train_loss), ""])
        if self.tb is not None:
            self.tb.add_scalar("loss/train_step", train_loss, step)

    def epoch_row(self, epoch: int, step: int, train_loss: float,
                  val_loss: float | None) -> None:
        """The epoch's summary, always its last row: mean training loss, validation loss."""
        self._write([epoch, step, repr(train_loss), "" if val_loss is None else repr(val_loss)])
        if self.tb is not None:
            self.tb.add_scalar("loss/train_epoch", train_loss, step)
            if val_loss is not None:
                self.tb.add_scalar("loss/val", val_loss, step)

    def _write(self, row: list[Any]) -> None:
        self._csv.writerow(row)
        self._handle.flush()

    def close(self) -> None:
        self._handle.close()
        if self.tb is not None:
            self.tb.close()


def _resume_identity(trainer: dict[str, Any], model: Any,
                     later: Mapping[str, Any]) -> dict[str, Any]:
    """What must match to resume: the configs less RESUMABLE_CHANGES, also where a method's
    own config mirrors one of them (every method config holds `epochs`), and less the
    `later` options (TrainingOptions.later_options) at their defaults: a checkpoint that
    lacks one trained the same way, so both must compare equal."""
    def later_default(key: str, value: Any) -> bool:
        return key in later and later[key] == value

    kept = {k: v for k, v in trainer.items()
            if k not in RESUMABLE_CHANGES and not later_default(k, v)}
    if isinstance(model, dict):
        model = {k: v for k, v in model.items()
                 if not (k in RESUMABLE_CHANGES and trainer.get(k) == v)
                 and not later_default(k, v)}
    return {"trainer": kept, "model": model}


def _check_resumable(info: Any, config: dict[str, Any], data_digest: str,
                     later: Mapping[str, Any]) -> None:
    if info.data_digest != data_digest:
        raise TrainingError(f"cannot resume {info.path}: it was trained on data "
                            f"{info.data_digest[:16]}, this run has {data_digest[:16]} "
                            f"(use a new out_dir or resume=False)")
    stored = _resume_identity(info.config.get("trainer", {}), info.config.get("model"), later)
    wanted = _resume_identity(config["trainer"], config["model"], later)
    diff = differing_keys(stored, wanted)
    if diff:
        raise TrainingError(f"cannot resume {info.path}: config differs in "
                            f"{', '.join(diff)} (use a new out_dir or resume=False)")


def _amp_dtype(device: torch.device, enabled: bool) -> torch.dtype | None:
    if not enabled or device.type != "cuda":
        return None
    return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16


def _loader(dataset: Dataset, config: TrainingOptions, shuffle: bool, device: torch.device,
            generator: torch.Generator, collate_fn: Callable | None) -> DataLoader:
    return DataLoader(dataset, batch_size=config.batch_size, shuffle=shuffle,
                      num_workers=config.num_workers, generator=generator,
                      worker_init_fn=_worker_init if config.num_workers else None,
                      pin_memory=device.type == "cuda", collate_fn=collate_fn)


def _validate(model: torch.nn.Module, loss_fn: LossFn, loader: DataLoader,
              device: torch.device, amp: torch.dtype | None) -> float | None:
    model.eval()
    total, count = 0.0, 0
    with torch.no_grad():
        for batch in loader:
            n = _batch_size(batch) or 1
            batch = to_device(batch, device)
            with torch.autocast(device.type, dtype=amp, enabled=amp is not None):
                loss = loss_fn(model, batch)
            total += float(loss) * n
            count += n
    return total / count if count else None


def train(model: torch.nn.Module, loss_fn: LossFn, train_dataset: Dataset,
          val_dataset: Dataset | None, config: TrainingOptions, out_dir: str | os.PathLike,
          data_digest: str, *, run: TrainingRun | None = None,
          model_config: Mapping[str, Any] | None = None,
          resume: bool = False, collate_fn: Callable | None = None) -> TrainResult:
    """Train `model` for `config.epochs` epochs (see the module docstring).

    `loss_fn(model, batch)` returns the mean loss of a batch as a scalar tensor; it is
    called in train mode with gradients, and in eval mode under no_grad for validation.
    `data_digest` identifies the training data (e.g. the dataset's parameters digest) and
    `model_config` the method's hyper-parameters; both are stored in every checkpoint and
    must match to resume. With `resume=True` training continues from
    `out_dir/checkpoints/last` if it exists (else starts afresh); with `resume=False` an
    existing checkpoint there is refused rather than overwritten.
    """
    out = Path(out_dir)
    last = out / "checkpoints" / "last"
    run = run or TrainingRun()
    later = type(config).later_defaults()
    full_config = {"trainer": trainer_config(config, run),
                   "model": jsonable(dict(model_config or {}), "model_config")}
    device = _resolve_device(run.device)
    model.to(device)
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.lr,
                                  weight_decay=config.weight_decay)
    amp = _amp_dtype(device, run.amp and config.precision == "autocast")
    scaler = torch.amp.GradScaler("cuda", enabled=amp == torch.float16)

    start_epoch, history, resumed_from = 0, [], None
    if last.exists():
        if not resume:
            raise TrainingError(f"{out} already holds a checkpoint ({last}); pass resume=True "
                                f"to continue it or use a new out_dir")
        try:
            info = read_checkpoint(last)
        except CheckpointError as e:
            raise TrainingError(f"cannot resume: {e}") from e
        _check_resumable(info, full_config, data_digest, later)
        load_checkpoint(last, model, optimizer, map_location=device,
                        scaler=scaler if scaler.is_enabled() else None)
        start_epoch = resumed_from = info.epoch
        history = list(info.extra.get("history", []))
        print(f"training: resuming after epoch {info.epoch} of {config.epochs} ({last})",
              file=sys.stderr)
    # a fresh start says nothing: "no checkpoint" read like an error on every first run

    train_gen, val_gen = torch.Generator(), torch.Generator()
    train_loader = _loader(train_dataset, config, True, device, train_gen, collate_fn)
    val_loader = (None if val_dataset is None or len(val_dataset) == 0  # type: ignore[arg-type]
                  else _loader(val_dataset, config, False, device, val_gen, collate_fn))
    steps_per_epoch = len(train_loader)
    if steps_per_epoch == 0:
        raise TrainingError("the training dataset is empty")
    out.mkdir(parents=True, exist_ok=True)
    logger = _Logger(out, start_epoch, start_epoch * steps_per_epoch)
    try:
        with _deterministic(device.type == "cpu"):
            for epoch in range(start_epoch + 1, config.epochs + 1):
                epoch_seed = _epoch_seed(run.seed, epoch)
                seed_everything(epoch_seed)
                train_gen.manual_seed(epoch_seed)
                val_gen.manual_seed(epoch_seed)
                for dataset in (train_dataset, val_dataset):  # epoch-dependent augmentation
                    if hasattr(dataset, "set_epoch"):
                        dataset.set_epoch(epoch)
                train_loss = _train_epoch(model, loss_fn, optimizer, scaler, train_loader,
                                          device, amp, config, run, epoch, steps_per_epoch,
                                          logger)
                val_loss = (None if val_loader is None
                            else _validate(model, loss_fn, val_loader, device, amp))
                step = epoch * steps_per_epoch
                logger.epoch_row(epoch, step, train_loss, val_loss)
                history.append({"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss})
                extra = {"history": history, "steps_per_epoch": steps_per_epoch}
                save_checkpoint(last, full_config, model, optimizer, epoch=epoch,
                                data_digest=data_digest, extra=extra,
                                scaler=scaler if scaler.is_enabled() else None)
                if run.keep_epoch_checkpoints:
                    save_checkpoint(out / "checkpoints" / f"epoch-{epoch}", full_config, model,
                                    optimizer, epoch=epoch, data_digest=data_digest,
                                    extra=extra,
                                    scaler=scaler if scaler.is_enabled() else None)
    finally:
        logger.close()
    return TrainResult(out_dir=out, checkpoint=last, epochs_completed=len(history),
                       train_losses=[h["train_loss"] for h in history],
                       val_losses=[h["val_loss"] for h in history], resumed_from=resumed_from,
                       history=history)


def scheduled_lr(config: TrainingOptions, step: int, steps_per_epoch: int) -> float:
    """The learning rate of training step `step` (1-based over the run). Computed from the
    step rather than kept in a torch LR scheduler, whose state a resume would have to
    restore and which could not follow a resume that changes `epochs`."""
    if config.lr_schedule == "constant":
        return config.lr
    total = config.epochs * steps_per_epoch
    return config.lr * 0.5 * (1.0 + math.cos(math.pi * min(step - 1, total) / total))


def _train_epoch(model: torch.nn.Module, loss_fn: LossFn, optimizer: torch.optim.Optimizer,
                 scaler: torch.amp.GradScaler, loader: DataLoader, device: torch.device,
                 amp: torch.dtype | None, config: TrainingOptions, run: TrainingRun,
                 epoch: int, steps_per_epoch: int, logger: _Logger) -> float:
    """One pass over `loader`; returns the sample-weighted mean training loss."""
    model.train()
    epoch_total, epoch_count = 0.0, 0
    window_total, window_steps = 0.0, 0
    shown = run.progress and progress_enabled()  # `--no-progress` hides every method's bar
    bar = tqdm(loader, desc=f"epoch {epoch}/{config.epochs}", disable=not shown, leave=False,
               file=sys.stderr, dynamic_ncols=True)
    for i, batch in enumerate(bar, start=1):
        step = (epoch - 1) * steps_per_epoch + i
        n = _batch_size(batch) or 1
        batch = to_device(batch, device)
        with torch.autocast(device.type, dtype=amp, enabled=amp is not None):
            loss = loss_fn(model, batch)
        value = float(loss.detach())
        if not math.isfinite(value):
            raise TrainingError(f"loss is {value} at epoch {epoch}, step {step}")
        optimizer.zero_grad(set_to_none=True)
        scaler.scale(loss).backward()
        for group in optimizer.param_groups:
            group["lr"] = scheduled_lr(config, step, steps_per_epoch)
        if config.grad_clip is not None:
            scaler.unscale_(optimizer)
            torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
        scaler.step(optimizer)
        scaler.update()
        epoch_total += value * n
        epoch_count += n
        window_total += value
        window_steps += 1
        if step % run.log_every == 0:
            logger.step_row(epoch, step, window_total / window_steps)
            window_total, window_steps = 0.0, 0
        bar.set_postfix(loss=f"{value:.4g}")
    bar.close()
    return epoch_total / max(epoch_count, 1)


def train_method(model: torch.nn.Module, loss_fn: LossFn, datasets: tuple[Dataset, Dataset],
                 demos: Any, config: TrainingOptions, run: TrainingRun,
                 model_config: Mapping[str, Any], out_dir: str | os.PathLike
                 ) -> tuple[str, int]:
    """What every learned method's training does around `train`
    (baselines/common/learned.py): resume in `out_dir`, keyed by the demonstrations'
    parameters digest and `model_config`, validate when the validation split has samples,
    then load the finished weights into `model`. Returns (data digest, epochs completed),
    which the policy records."""
    train_dataset, val_dataset = datasets
    digest = parameters_digest(demos.parameters)
    result = train(model, loss_fn, train_dataset, val_dataset if len(val_dataset) else None,
                   config, out_dir, data_digest=digest, run=run, model_config=model_config,
                   resume=True)
    load_checkpoint(result.checkpoint, model)
    return digest, result.epochs_completed
