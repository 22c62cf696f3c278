"""Typed method configurations: one dataclass per method, named presets, JSON on disk.

A method declares `config_class` (a dataclass whose fields are its options, with the
defaults) and `presets` (named instances: `tiny` for tests, `small` for real CPU runs,
`paper` for the published hyper-parameters on a GPU). The command line picks a preset
with `--method-preset` and overrides fields with `--method-config '{...}'`; the resolved
config is a plain JSON object, recorded in run.json, in the summary and in checkpoints.

A method that takes no options declares `config_class = NoConfig`. A method without
`config_class` (a plugin written before typed configs) runs as before when no key is
given, and a key given to it is refused in one line saying to declare its config: an
undeclared key would otherwise be accepted in silence, and a misspelt option would run
the wrong experiment (README "Methods and plugins").
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields, is_dataclass, replace
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from harness.methods.base import Method

PRESET_NAMES: tuple[str, ...] = ("tiny", "small", "paper")


@dataclass(frozen=True)
class NoConfig:
    """The `config_class` of a method that takes no options: every key is refused."""


def resolve_config(method: type[Method] | Method, preset: str | None,
                   overrides: dict[str, Any]) -> dict[str, Any]:
    """The method's config: its preset (or its defaults) with `overrides` applied.

    Unknown presets and unknown keys are one-line ValueErrors naming the valid choices.
    """
    name = method.name or type(method).__name__
    cls = method.config_class
    if cls is None:
        if preset is not None:
            raise ValueError(f"method {name!r} has no presets (it takes --method-config "
                             "only); drop --method-preset")
        if overrides:
            raise ValueError(
                f"method {name!r} declares no config_class, so its config key "
                f"{sorted(overrides)[0]!r} cannot be checked; its plugin declares "
                "`config_class`, a dataclass of the options it reads (or "
                "harness.methods.config.NoConfig for none; README \"Methods and plugins\")")
        return {}
    presets = method.presets
    if preset is None:
        base = presets.get(method.default_preset, cls()) if method.default_preset else cls()
    elif preset in presets:
        base = presets[preset]
    else:
        valid = ", ".join(presets) or "(none)"
        raise ValueError(f"unknown preset {preset!r} for method {name!r}; valid presets: "
                         f"{valid}")
    valid_keys = [f.name for f in fields(cls)]
    unknown = sorted(set(overrides) - set(valid_keys))
    if unknown:
        raise ValueError(f"unknown {name} config key {unknown[0]!r}; valid keys: "
                         f"{', '.join(valid_keys) or '(none)'}")
    return asdict(replace(base, **overrides))


def check_config_declaration(cls: type[Method]) -> None:
    """At registration: the config class is a dataclass and every preset is JSON.

    As ManiSkill checks its env kwargs: a config that cannot be written to run.json or a
    checkpoint would make a run impossible to describe, so it is refused up front.
    """
    config_class = cls.config_class
    if config_class is None:
        if cls.presets:
            raise TypeError(f"method {cls.name!r} has presets but no config_class")
        return
    if not (isinstance(config_class, type) and is_dataclass(config_class)):
        raise TypeError(f"method {cls.name!r}: config_class must be a dataclass")
    for preset, value in {"defaults": config_class(), **cls.presets}.items():
        if not isinstance(value, config_class):
            raise TypeError(f"method {cls.name!r}: preset {preset!r} is a "
                            f"{type(value).__name__}, not a {config_class.__name__}")
        try:
            json.dumps(asdict(value), allow_nan=False)
        except (TypeError, ValueError) as err:
            raise TypeError(f"method {cls.name!r}: preset {preset!r} is not "
                            f"JSON-serialisable ({err})") from err
    if cls.default_preset is not None and cls.default_preset not in cls.presets:
        raise TypeError(f"method {cls.name!r}: default_preset {cls.default_preset!r} is not "
                        f"one of its presets ({', '.join(cls.presets)})")
