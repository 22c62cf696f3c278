"""Typed method configs: presets, overrides, refusals, registration checks; a light list."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass, field
from typing import ClassVar

import pytest

from harness.cli import main
from harness.methods.base import Method, Policy
from harness.methods.config import NoConfig, check_config_declaration, resolve_config
from harness.types import Action


@dataclass(frozen=True)
class _Config:
    width: int = 8
    lr: float = 1e-3
    layers: list = field(default_factory=lambda: [1, 2])


class _Configured(Method):
    name = "configured"
    config_class = _Config
    presets: ClassVar[dict] = {"tiny": _Config(width=2), "paper": _Config(width=768, lr=1e-4)}
    default_preset = "tiny"

    def build(self, config, seed) -> Policy:
        class _P(Policy):
            def act(self, observation):
                return Action.single((0.0, 0.0), (0.0, 0.0))
        return _P()


def test_presets_and_overrides_resolve_to_plain_json():
    assert resolve_config(_Configured, None, {}) == {"width": 2, "lr": 1e-3, "layers": [1, 2]}
    assert resolve_config(_Configured, "paper", {"lr": 3e-4})["lr"] == 3e-4
    assert resolve_config(_Configured, "paper", {})["width"] == 768


@pytest.mark.parametrize(("preset", "overrides", "message"), [
    ("huge", {}, "unknown preset 'huge' for method 'configured'; valid presets: tiny, paper"),
    (None, {"widht": 3}, "unknown configured config key 'widht'; valid keys: width, lr, layers"),
])
def test_unknown_presets_and_keys_are_one_line_errors(preset, overrides, message):
    with pytest.raises(ValueError) as err:
        resolve_config(_Configured, preset, overrides)
    assert str(err.value) == message


class _Undeclared(Method):
    """A plugin written before typed configs: no config_class."""

    name = "undeclared"

    def build(self, config, seed) -> Policy:
        return _Configured().build(config, seed)


class _TakesNone(_Undeclared):
    name = "takes_none"
    config_class = NoConfig


def test_a_method_without_config_class_runs_without_keys_and_refuses_any_key():
    assert resolve_config(_Undeclared, None, {}) == {}  # as before: it still runs
    with pytest.raises(ValueError) as err:
        resolve_config(_Undeclared, None, {"pick_ofset_m": 0.1, "b": 2})
    message = str(err.value)
    assert "\n" not in message and "'b'" in message  # the first key, sorted
    assert "declares no config_class" in message and "NoConfig" in message
    with pytest.raises(ValueError, match="has no presets"):
        resolve_config(_Undeclared, "tiny", {})


def test_no_config_declares_that_a_method_takes_no_options():
    check_config_declaration(_TakesNone)
    assert resolve_config(_TakesNone, None, {}) == {}
    with pytest.raises(ValueError) as err:
        resolve_config(_TakesNone, None, {"width": 3})
    assert str(err.value) == "unknown takes_none config key 'width'; valid keys: (none)"


@pytest.mark.parametrize(("method", "config", "message"), [
    ("centre", '{"jitter": 2}', "method 'centre' declares no config_class, so its config key "
     "'jitter' cannot be checked"),
    ("misbehaving", '{"mode": ["ok"]}',
     "unknown misbehaving config key 'mode'; valid keys: modes"),
])
def test_installed_plugins_refuse_undeclared_keys_in_one_line(method, config, message,
                                                              plugin_env, tmp_path):
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "harness.cli", "eval", "--method", method, "--method-config",
         config, "--task", "corner", "--preset", "tiny", "--episodes", "1", "--out", str(out),
         "--cache", str(tmp_path / "cache"), "--no-progress"],
        capture_output=True, text=True, env=plugin_env, timeout=120)
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("harness: error: " + message)
    assert not out.exists()  # refused before any work


def test_registration_refuses_a_config_that_cannot_be_written_as_json():
    @dataclass(frozen=True)
    class Bad:
        blob: object = field(default_factory=object)

    class BadMethod(_Configured):
        name = "bad"
        config_class = Bad
        presets: ClassVar[dict] = {}
        default_preset = None

    with pytest.raises(TypeError, match="not JSON-serialisable"):
        check_config_declaration(BadMethod)

    class WrongPreset(_Configured):
        name = "wrong"
        presets: ClassVar[dict] = {"tiny": {"width": 2}}

    with pytest.raises(TypeError, match="preset 'tiny' is a dict"):
        check_config_declaration(WrongPreset)


def test_a_checkpoint_refuses_config_flags_in_one_line(tmp_path, capsys):
    code = main(["eval", "--method", "oracle", "--task", "corner", "--checkpoint",
                 str(tmp_path), "--method-config", '{"pick_offset_m": 0.01}', "--out",
                 str(tmp_path / "o"), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "carries its own config" in err


def test_listing_and_oracle_import_no_torch(plugin_env):
    """`harness list` (plugins included) and the oracle never import torch: a learned
    method's module must stay light until it trains or loads."""
    code = ("import sys; from harness.cli import main; main(['list']); "
            "from harness.methods.registry import get_method; get_method('oracle'); "
            "print(sorted(m for m in sys.modules if m == 'torch' or m.startswith('torch.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=plugin_env, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
