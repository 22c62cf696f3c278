"""baselines/common/trainer.py: seeded, resumable bit for bit on CPU, logged, guarded."""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass, replace
from itertools import pairwise
from typing import ClassVar

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from torch.utils.data import TensorDataset  # noqa: E402

from baselines.common import trainer  # noqa: E402
from baselines.common.checkpoint import read_checkpoint  # noqa: E402
from baselines.common.options import TrainingOptions  # noqa: E402
from baselines.common.trainer import TrainingError, TrainingRun, seed_everything  # noqa: E402
from harness.util.progress import progress_hidden  # noqa: E402

CONFIG = TrainingOptions(epochs=2, batch_size=8, lr=1e-2)
RUN = TrainingRun(seed=3, device="cpu", log_every=2, progress=False)


def train(*args, run: TrainingRun = RUN, **kw):
    """The trainer with this module's TrainingRun unless a test gives its own."""
    return trainer.train(*args, run=run, **kw)


def _data():
    g = torch.Generator().manual_seed(0)
    x = torch.randn(44, 1, 6, 6, generator=g)
    y = (x.mean((1, 2, 3)) > 0).long()
    return TensorDataset(x[:36], y[:36]), TensorDataset(x[36:], y[36:])


def _model() -> torch.nn.Module:
    seed_everything(0)
    return torch.nn.Sequential(torch.nn.Conv2d(1, 4, 3), torch.nn.ReLU(), torch.nn.Flatten(),
                               torch.nn.Dropout(0.3), torch.nn.Linear(64, 2))


def _loss(model, batch):
    x, y = batch
    return torch.nn.functional.cross_entropy(model(x), y)


def _log(out) -> list[list[str]]:
    with open(out / "log.csv", newline="") as handle:
        return list(csv.reader(handle))


def _run(out, config=CONFIG, model=None, loss=_loss, model_config=None, **kw):
    model = model if model is not None else _model()
    train_ds, val_ds = _data()
    return model, train(model, loss, train_ds, val_ds, config, out, data_digest="digest-1",
                        model_config=model_config or {"width": 4}, **kw)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("straight")
    model, result = _run(out)
    return out, model, result


def _crash_in_epoch_two(model, batch):
    if not model.training:
        return _loss(model, batch)
    _crash_in_epoch_two.calls += 1
    if _crash_in_epoch_two.calls > 7:  # 5 steps per epoch: dies at step 3 of epoch 2
        raise KeyboardInterrupt
    return _loss(model, batch)


@pytest.mark.parametrize("interruption", ["after epoch 1", "killed in epoch 2"])
def test_resume_equals_an_uninterrupted_run_bit_for_bit(tmp_path, uninterrupted, interruption):
    out0, model0, result0 = uninterrupted
    if interruption == "after epoch 1":
        _run(tmp_path, replace(CONFIG, epochs=1))
    else:
        _crash_in_epoch_two.calls = 0
        with pytest.raises(KeyboardInterrupt):
            _run(tmp_path, loss=_crash_in_epoch_two)
        assert len(_log(tmp_path)) > len(_log(out0)) // 2  # epoch 2 had logged rows
    model = _model()
    torch.nn.init.zeros_(model[0].weight)  # whatever it starts as, resume loads epoch 1
    _, result = _run(tmp_path, model=model, resume=True)
    assert result.resumed_from == 1 and result.epochs_completed == 2
    s0, s1 = model0.state_dict(), model.state_dict()
    assert all(torch.equal(s0[k], s1[k]) for k in s0)
    assert _log(tmp_path) == _log(out0)
    assert result.train_losses == result0.train_losses
    assert result.val_losses == result0.val_losses


def test_logs_checkpoint_and_progress(uninterrupted, capsys):
    out, _, result = uninterrupted
    rows = _log(out)
    assert rows[0] == ["epoch", "step", "train_loss", "val_loss"]
    # 36 samples / 8 = 5 steps an epoch: a row every 2 steps, then the epoch's summary
    assert [(r[0], r[1], r[3] != "") for r in rows[1:]] == [
        ("1", "2", False), ("1", "4", False), ("1", "5", True),
        ("2", "6", False), ("2", "8", False), ("2", "10", False), ("2", "10", True)]
    assert [float(r[3]) for r in rows[1:] if r[3]] == result.val_losses
    assert result.train_losses[1] < result.train_losses[0]
    info = read_checkpoint(result.checkpoint)
    assert info.epoch == 2 and info.data_digest == "digest-1"
    assert info.config["model"] == {"width": 4} and info.config["trainer"]["lr"] == 1e-2
    pytest.importorskip("tensorboard")
    assert any(p.name.startswith("events.out.tfevents") for p in (out / "tb").iterdir())


def test_progress_bar_and_determinism_setting_restored(tmp_path, capsys):
    assert not torch.are_deterministic_algorithms_enabled()
    _run(tmp_path, replace(CONFIG, epochs=1), run=replace(RUN, progress=True))
    assert "epoch 1/1" in capsys.readouterr().err
    assert not torch.are_deterministic_algorithms_enabled()


def test_a_fresh_training_prints_nothing_and_a_resume_says_where_it_goes_on(tmp_path,
                                                                            capsys):
    _run(tmp_path, replace(CONFIG, epochs=1), resume=True)  # as `harness train` asks
    assert capsys.readouterr().err == ""
    _, result = _run(tmp_path, resume=True)
    assert result.resumed_from == 1
    assert capsys.readouterr().err.splitlines() == [
        f"training: resuming after epoch 1 of 2 ({tmp_path / 'checkpoints' / 'last'})"]


def test_resume_refuses_other_data_or_config_in_one_line(tmp_path):
    _run(tmp_path, replace(CONFIG, epochs=1))
    train_ds, val_ds = _data()
    with pytest.raises(TrainingError, match="data digest-1, this run has digest-2"):
        train(_model(), _loss, train_ds, val_ds, CONFIG, tmp_path, "digest-2",
              model_config={"width": 4}, resume=True)
    with pytest.raises(TrainingError, match=r"config differs in model\.width, trainer\.lr$"
                       r"|config differs in model\.width, trainer\.lr \("):
        train(_model(), _loss, train_ds, val_ds, replace(CONFIG, lr=0.5), tmp_path,
              "digest-1", model_config={"width": 5}, resume=True)
    with pytest.raises(TrainingError, match="already holds a checkpoint"):
        _run(tmp_path)


def test_a_non_finite_loss_stops_training(tmp_path):
    with pytest.raises(TrainingError, match="loss is nan at epoch 1, step 1"):
        _run(tmp_path, loss=lambda model, batch: _loss(model, batch) * float("nan"))


def test_without_tensorboard_the_csv_log_remains(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)
    _run(tmp_path, replace(CONFIG, epochs=1))
    assert "tensorboard is not installed" in capsys.readouterr().err
    assert not (tmp_path / "tb").exists() and len(_log(tmp_path)) == 4


class _EpochAware(TensorDataset):
    """A dataset that records the epochs it is told (DemoTorchDataset's augmentation)."""

    def __init__(self, *tensors):
        super().__init__(*tensors)
        self.epochs: list[int] = []

    def set_epoch(self, epoch: int) -> None:
        self.epochs.append(epoch)


def test_every_epoch_is_announced_to_the_datasets(tmp_path):
    """Augmentation draws depend on (seed, epoch, index): without set_epoch every epoch
    would see the same augmented copies."""
    train_ds, val_ds = _data()
    train_ds, val_ds = _EpochAware(*train_ds.tensors), _EpochAware(*val_ds.tensors)
    train(_model(), _loss, train_ds, val_ds, replace(CONFIG, epochs=3), tmp_path,
          data_digest="digest-1", model_config={"width": 4})
    assert train_ds.epochs == [1, 2, 3] and val_ds.epochs == [1, 2, 3]


def test_more_epochs_resume_also_where_the_method_config_mirrors_them(tmp_path):
    """A method whose own config carries `epochs` (BiFold's) resumes with another count;
    any other change of the method config is still refused."""
    train_ds, val_ds = _data()
    train(_model(), _loss, train_ds, val_ds, replace(CONFIG, epochs=1), tmp_path,
          data_digest="digest-1", model_config={"width": 4, "epochs": 1})
    result = train(_model(), _loss, train_ds, val_ds, replace(CONFIG, epochs=2), tmp_path,
                   data_digest="digest-1", model_config={"width": 4, "epochs": 2}, resume=True)
    assert result.resumed_from is not None and result.epochs_completed == 2
    with pytest.raises(TrainingError, match=r"model\.width"):
        train(_model(), _loss, train_ds, val_ds, replace(CONFIG, epochs=3), tmp_path,
              data_digest="digest-1", model_config={"width": 5, "epochs": 3}, resume=True)


@pytest.mark.parametrize("hidden", [False, True])
def test_no_progress_hides_the_bar_of_a_method_that_asked_for_one(tmp_path, capsys, hidden):
    with progress_hidden(hidden):  # what `harness ... --no-progress` wraps its work in
        _run(tmp_path, replace(CONFIG, epochs=1), run=replace(RUN, progress=True))
    assert ("epoch 1/1" in capsys.readouterr().err) is not hidden


class _Augmenting(TensorDataset):
    """Adds noise drawn from (epoch, index), as the shared augmentation draws from
    (seed, epoch, index) (baselines/common/data.py): the same samples in any process."""

    epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __getitem__(self, index):
        x, y = super().__getitem__(index)
        noise = np.random.default_rng([self.epoch, index]).normal(0, 0.1, x.shape)
        return x + torch.from_numpy(noise).float(), y


def test_dataloader_workers_build_the_same_batches_as_the_training_process(tmp_path):
    """num_workers only moves the batch building into other processes: the weights and the
    log come out the same as with 0, and a resume may change it."""
    train_ds, val_ds = _data()
    results = {}
    for workers in (0, 2):
        model = _model()
        train(model, _loss, _Augmenting(*train_ds.tensors), _Augmenting(*val_ds.tensors),
              replace(CONFIG, num_workers=workers), tmp_path / str(workers),
              data_digest="digest-1", model_config={"width": 4})
        results[workers] = model.state_dict(), _log(tmp_path / str(workers))
    (s0, log0), (s2, log2) = results[0], results[2]
    assert all(torch.equal(s0[k], s2[k]) for k in s0)
    assert log0 == log2
    more = train(_model(), _loss, _Augmenting(*train_ds.tensors), _Augmenting(*val_ds.tensors),
                 replace(CONFIG, epochs=3, num_workers=1), tmp_path / "0",
                 data_digest="digest-1", model_config={"width": 4}, resume=True)
    assert more.resumed_from == 2 and more.epochs_completed == 3


def test_a_methods_num_workers_reaches_the_trainer_and_a_negative_one_is_refused():
    options = TrainingOptions(num_workers=2)
    assert trainer.trainer_config(options, RUN)["num_workers"] == 2
    with pytest.raises(ValueError, match=r"^num_workers must be 0 .* \(got -1\)$"):
        TrainingOptions(num_workers=-1)


def test_the_cosine_schedule_decays_to_zero_and_resumes_bit_for_bit(tmp_path):
    from baselines.common.trainer import scheduled_lr

    cosine = replace(CONFIG, lr_schedule="cosine")
    steps = 5  # 36 samples in batches of 8
    lrs = [scheduled_lr(cosine, step, steps) for step in range(1, 2 * steps + 1)]
    assert lrs[0] == cosine.lr and all(a > b for a, b in pairwise(lrs))
    assert 0 < lrs[-1] < cosine.lr / 30
    assert {scheduled_lr(CONFIG, step, steps) for step in range(1, 11)} == {CONFIG.lr}
    straight, _ = _run(tmp_path / "straight", cosine)
    _crash_in_epoch_two.calls = 0  # killed in epoch 2, then the same command again
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path / "resumed", cosine, loss=_crash_in_epoch_two)
    resumed, result = _run(tmp_path / "resumed", cosine, model=_model(), resume=True)
    assert result.resumed_from == 1
    s0, s1 = straight.state_dict(), resumed.state_dict()
    assert all(torch.equal(s0[k], s1[k]) for k in s0)
    constant, _ = _run(tmp_path / "constant")
    assert not torch.equal(constant.state_dict()["4.weight"], s0["4.weight"])
    with pytest.raises(ValueError, match=r"^lr_schedule must be one of constant, cosine "
                                         r"\(got 'linear'\)$"):
        replace(CONFIG, lr_schedule="linear")


def test_a_checkpoint_from_before_lr_schedule_and_num_workers_still_resumes(tmp_path):
    """Checkpoints written before these options existed lack them in both configs; they
    trained with a constant lr in the training process, so they resume as such."""
    from baselines.common.checkpoint import load_checkpoint, save_checkpoint

    model, _ = _run(tmp_path, replace(CONFIG, epochs=1),
                    model_config={"width": 4, "lr_schedule": "constant", "num_workers": 0})
    last = tmp_path / "checkpoints" / "last"
    info = read_checkpoint(last)
    old = {"trainer": {k: v for k, v in info.config["trainer"].items()
                       if k not in ("lr_schedule", "num_workers")}, "model": {"width": 4}}
    optimizer = torch.optim.AdamW(model.parameters())
    load_checkpoint(last, model, optimizer)
    save_checkpoint(last, old, model, optimizer, epoch=1, data_digest=info.data_digest,
                    extra=info.extra)
    _, result = _run(tmp_path, model_config={"width": 4, "lr_schedule": "constant",
                                             "num_workers": 0}, resume=True)
    assert result.resumed_from == 1 and result.epochs_completed == 2
    with pytest.raises(TrainingError, match=r"config differs in .*lr_schedule"):
        _run(tmp_path, replace(CONFIG, epochs=3, lr_schedule="cosine"), resume=True)


@dataclass(frozen=True)
class _LaterOptions(TrainingOptions):
    """A method's config that declares options of its own added after checkpoints were
    written (as baselines/deng/config.py declares place_conditioning and place_loss)."""

    later_options: ClassVar[tuple[str, ...]] = (*TrainingOptions.later_options,
                                                "place_conditioning", "place_loss")
    place_conditioning: str = "none"
    place_loss: str = "bce"


def test_a_checkpoint_from_before_a_methods_later_option_still_resumes(tmp_path):
    """Checkpoints that lack a method's later options trained as their defaults: those
    resume, any other value is refused."""
    from baselines.common.checkpoint import load_checkpoint, save_checkpoint

    config = _LaterOptions(epochs=2, batch_size=8, lr=1e-2)
    later = {"width": 4, "place_conditioning": "none", "place_loss": "bce"}
    model, _ = _run(tmp_path, replace(config, epochs=1), model_config=later)
    last = tmp_path / "checkpoints" / "last"
    info = read_checkpoint(last)
    old = {"trainer": info.config["trainer"], "model": {"width": 4}}
    optimizer = torch.optim.AdamW(model.parameters())
    load_checkpoint(last, model, optimizer)
    save_checkpoint(last, old, model, optimizer, epoch=1, data_digest=info.data_digest,
                    extra=info.extra)
    with pytest.raises(TrainingError, match=r"config differs in .*place_loss"):
        _run(tmp_path, replace(config, place_loss="cross_entropy"),
             model_config={**later, "place_loss": "cross_entropy"}, resume=True)
    _, result = _run(tmp_path, config, model_config=later, resume=True)
    assert result.resumed_from == 1 and result.epochs_completed == 2
