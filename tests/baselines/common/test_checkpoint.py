"""baselines/common/checkpoint.py: round trip, device mapping, atomic and checked saves."""

from __future__ import annotations

import json
import os

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from baselines.common import checkpoint as ckpt  # noqa: E402
from baselines.common.checkpoint import (  # noqa: E402
    CheckpointError,
    load_checkpoint,
    read_checkpoint,
    save_checkpoint,
)


def _model(seed: int) -> torch.nn.Module:
    torch.manual_seed(seed)
    return torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.BatchNorm1d(8),
                               torch.nn.Linear(8, 2))


def _trained(seed: int = 0):
    model = _model(seed)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-2)
    model(torch.randn(5, 4)).sum().backward()
    opt.step()
    return model, opt


def _same(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def test_round_trip(tmp_path):
    model, opt = _trained()
    config = {"model": {"hidden": 8, "sizes": (4, 2)}, "lr": 1e-2}
    path = save_checkpoint(tmp_path / "last", config, model, opt, epoch=3,
                           data_digest="abc", extra={"history": [1.5]})
    assert sorted(p.name for p in path.iterdir()) == sorted(ckpt.FILES)
    assert [p.name for p in tmp_path.iterdir()] == ["last"]  # no temporaries left
    other, other_opt = _trained(seed=1)
    info = load_checkpoint(path, other, other_opt)
    assert _same(model, other)
    assert info.epoch == 3 and info.data_digest == "abc" and info.extra == {"history": [1.5]}
    assert info.config == {"model": {"hidden": 8, "sizes": [4, 2]}, "lr": 1e-2}
    assert str(opt.state_dict()) == str(other_opt.state_dict())
    # saving again replaces the checkpoint whole
    save_checkpoint(path, config, other, epoch=4, data_digest="abc")
    assert read_checkpoint(path).epoch == 4
    with pytest.raises(CheckpointError, match="no optimizer state"):
        load_checkpoint(path, other, other_opt)


def test_tensors_from_another_device_load_on_cpu(tmp_path, monkeypatch):
    """No CUDA here, so the two device paths are checked as they work: safetensors keeps
    no device and `load_model(device=...)` places tensors; optimizer.pt records a location
    per storage, faked here as "cuda:0" by torch.save's location tagger, and only loads
    on a CPU-only machine because torch.load gets map_location."""
    model, opt = _trained()
    with monkeypatch.context() as m:
        m.setattr(torch.serialization, "location_tag", lambda storage: "cuda:0")
        save_checkpoint(tmp_path / "c", {}, model, opt, epoch=1, data_digest="d")
    if not torch.cuda.is_available():  # the fake is real: without map_location it fails
        with pytest.raises(RuntimeError, match="CUDA"):
            torch.load(tmp_path / "c" / ckpt.OPTIMIZER_FILE, weights_only=True)
    other, other_opt = _trained(seed=1)
    load_checkpoint(tmp_path / "c", other, other_opt, map_location="cpu")
    assert _same(model, other)
    state = other_opt.state_dict()["state"]
    assert all(t.device.type == "cpu" for s in state.values() for t in s.values())
    from safetensors.torch import load_file
    weights = load_file(tmp_path / "c" / ckpt.MODEL_FILE, device="cpu")
    assert all(t.device.type == "cpu" for t in weights.values())


def test_incomplete_or_torn_checkpoints_are_refused_in_one_line(tmp_path):
    model, opt = _trained()
    path = save_checkpoint(tmp_path / "c", {}, model, opt, epoch=1, data_digest="d")
    (path / ckpt.STATE_FILE).unlink()
    with pytest.raises(CheckpointError) as e:
        read_checkpoint(path)
    assert str(e.value) == f"incomplete checkpoint {path}: missing state.json"
    path = save_checkpoint(path, {}, model, opt, epoch=1, data_digest="d")
    data = bytearray((path / ckpt.MODEL_FILE).read_bytes())
    data[-1] ^= 0xFF
    (path / ckpt.MODEL_FILE).write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match=r"torn checkpoint .*model\.safetensors"):
        load_checkpoint(path, _model(0))
    with pytest.raises(CheckpointError, match=r"no checkpoint at .*nowhere"):
        read_checkpoint(tmp_path / "nowhere")


def test_a_save_killed_midway_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    model, opt = _trained()
    path = save_checkpoint(tmp_path / "last", {}, model, opt, epoch=1, data_digest="d")

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(ckpt.torch, "save", killed)  # dies after the weights are written
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, {}, _model(1), opt, epoch=2, data_digest="d")
    assert [p.name for p in tmp_path.iterdir()] == ["last"]
    restored = _model(2)
    assert load_checkpoint(path, restored).epoch == 1 and _same(model, restored)


def test_a_model_of_another_shape_is_refused(tmp_path):
    model, _ = _trained()
    path = save_checkpoint(tmp_path / "c", {}, model, epoch=0, data_digest="d")
    with pytest.raises(CheckpointError, match="does not fit Linear"):
        load_checkpoint(path, torch.nn.Linear(4, 8))


class _Touch:
    """Unpickling this runs `touch path`."""

    def __init__(self, path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return os.system, (f"touch {self.path}",)


def test_optimizer_and_scaler_state_load_with_weights_only_and_a_payload_does_not_run(
        tmp_path):
    model, opt = _trained()
    scaler = torch.amp.GradScaler("cpu", init_scale=1024.0)
    path = save_checkpoint(tmp_path / "c", {}, model, opt, epoch=1, data_digest="d",
                           scaler=scaler)
    states = torch.load(path / ckpt.OPTIMIZER_FILE, weights_only=True)  # what load does
    assert states["scaler"]["scale"] == 1024.0
    other, other_opt = _trained(seed=1)
    other_scaler = torch.amp.GradScaler("cpu")
    load_checkpoint(path, other, other_opt, scaler=other_scaler)
    assert other_scaler.get_scale() == 1024.0
    assert str(opt.state_dict()) == str(other_opt.state_dict())
    # a crafted optimizer.pt, with state.json's digest updated to match it
    marker = tmp_path / "pwned"
    torch.save({"optimizer": _Touch(marker), "scaler": None}, path / ckpt.OPTIMIZER_FILE)
    state = json.loads((path / ckpt.STATE_FILE).read_text())
    state["sha256"][ckpt.OPTIMIZER_FILE] = ckpt.file_digest(path / ckpt.OPTIMIZER_FILE)
    (path / ckpt.STATE_FILE).write_text(json.dumps(state))
    with pytest.raises(CheckpointError) as info:
        load_checkpoint(path, other, other_opt)
    assert not marker.exists()
    message = str(info.value)
    assert "\n" not in message and f"{os.system.__module__}.system" in message
    assert message.startswith(f"checkpoint {path}: refused to load {ckpt.OPTIMIZER_FILE}")


def test_every_file_of_a_checkpoint_has_the_umask_mode(tmp_path):
    """safetensors writes 0600 and mkdtemp 0700; the checkpoint follows the umask."""
    model, opt = _trained()
    before = os.umask(0o027)
    try:
        target = save_checkpoint(tmp_path / "last", {"m": 1}, model, opt, epoch=1,
                                 data_digest="d")
    finally:
        os.umask(before)
    modes = {p.name: oct(p.stat().st_mode & 0o777) for p in [target, *target.iterdir()]}
    assert modes == {name: "0o750" if name == "last" else "0o640" for name in modes}, modes
    assert len(modes) == 5
