"""The restricted unpickler: the values Deng's and SoftGym's pickles hold come back; a
payload never runs; anything that is no pickle is one line."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest

from harness.util.safe_pickle import PickleRefused, load, loads


class _Payload:
    """A pickle whose loading would create `path` (os.system would run `touch`)."""

    def __init__(self, path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return os.system, (f"touch {self.path}",)


class _Exec:
    """The same through builtins.exec, a global of an admitted module."""

    def __init__(self, path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return exec, (f"open({self.path!r}, 'w').close()",)


def softgym_like() -> dict:
    """What SoftGym and Deng store: arrays of every kind they write, NumPy scalars (their
    ClothSize comes from np.random.randint), floats, strings, nested dicts and lists."""
    return {"configs": [{"ClothSize": [np.int64(41), np.int64(33)], "mass": np.float64(0.5),
                         "ClothStiff": [2.0, 0.5, 1.0], "flag": np.bool_(True),
                         "camera_params": {"default_camera": {"pos": np.array([0.0, 1, 0])}}}],
            "states": [{"particle_pos": np.arange(12, dtype=np.float32),
                        "phase": np.zeros(3, np.int32), "grid": np.ones((2, 3)).T,
                        "names": np.array(["a", 1], dtype=object), "raw": b"\x00\x01",
                        "ids": {1, 2}, "frozen": frozenset({3}), "buf": bytearray(b"z")}],
            "instruction": ["Fold the cloth in half."], "success": [0]}


def _same(a, b) -> None:
    assert type(a) is type(b), (type(a), type(b))
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _same(a[key], b[key])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _same(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    else:
        assert a == b


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_every_protocol_round_trips(protocol) -> None:
    data = softgym_like()
    _same(loads(pickle.dumps(data, protocol=protocol)), data)


@pytest.mark.parametrize("core", ["numpy.core", "numpy._core"])
def test_numpy_1_and_2_module_paths_both_load(core) -> None:
    """Protocols up to 3 name globals as text lines, so the other NumPy's spelling is a
    plain substitution: exactly what NumPy 1 (SoftGym's Python 3.6) writes."""
    data = softgym_like()
    raw = pickle.dumps(data, protocol=3)
    raw = raw.replace(b"numpy._core.", b"numpy.core.").replace(b"numpy.core.", f"{core}.".encode())
    assert f"c{core}.multiarray\n_reconstruct\n".encode() in raw
    assert f"c{core}.multiarray\nscalar\n".encode() in raw
    _same(loads(raw), data)


@pytest.mark.parametrize("payload", [_Payload, _Exec])
def test_a_payload_is_refused_before_it_runs(tmp_path, payload) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "All_1.pkl"
    path.write_bytes(pickle.dumps({"depth": [payload(marker)]}, protocol=4))
    with pytest.raises(PickleRefused) as info:
        load(path, holds="a Deng/SoftGym dataset")
    assert not marker.exists()
    message = str(info.value)
    name = f"{os.system.__module__}.system" if payload is _Payload else "builtins.exec"
    assert message == (f"{path}: refused to load pickle: it asks for {name}, which a "
                       "Deng/SoftGym dataset never holds (allowed: numpy arrays, dtypes and "
                       "built-in containers)")


@pytest.mark.parametrize("content, reason", [
    pytest.param(b"", "the file is empty", id="empty"),
    pytest.param(b"hello world\nthis is text\n",
                 r"\(it starts with b'hello world\\nthis', not a pickle's header\)", id="text"),
    pytest.param(b"# a comment\n", "not a pickle's header", id="comment"),
    pytest.param(pickle.dumps(softgym_like(), protocol=4)[:60], "truncated", id="truncated"),
    pytest.param(pickle.dumps(softgym_like(), protocol=2)[:-1], "ends before the pickle does",
                 id="no-stop"),
])
def test_what_is_no_pickle_is_one_line(tmp_path, content, reason) -> None:
    path = tmp_path / "x.pkl"
    path.write_bytes(content)
    with pytest.raises(PickleRefused, match=reason) as info:
        load(path, holds="a SoftGym cache")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: not a readable pickle (")
    assert message.endswith("); expected a SoftGym cache")
    assert isinstance(info.value, ValueError)  # the CLI prints it as `harness: error: ...`
