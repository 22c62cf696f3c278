"""Method registry: built-ins by name, third-party packages by entry point.

A plugin package declares, in its own pyproject.toml,

    [project.entry-points."harness.methods"]
    my_method = "my_package.module:MyMethod"

and `harness list` / `harness eval --method my_method` find it with no edit here (the
README, "Methods and plugins").

The built-in methods are named here as `"module:Class"` strings and imported on the first
lookup, so this module imports none of them and they need nothing from it: the methods
depend on the registry's interface (harness/methods/base.py), never the other way round.
`register_method` remains for code that registers a method class itself (tests,
benchmarks/episode_servers.py).
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from importlib.metadata import entry_points

from harness.methods.base import Method
from harness.methods.config import check_config_declaration

ENTRY_POINT_GROUP = "harness.methods"

#: The built-in methods: name -> "module:Class" of a `Method` subclass, imported lazily.
BUILTIN_METHODS: dict[str, str] = {
    "noop": "harness.methods.noop:Noop",
    "oracle": "harness.methods.oracle:Oracle",
    "random": "harness.methods.random_policy:Random",
}

_BUILTIN: dict[str, type[Method]] = {}
_BUILTINS_LOADED = False


def register_method(name: str) -> Callable[[type[Method]], type[Method]]:
    """Class decorator registering a method class under `name` (the built-ins are listed in
    BUILTIN_METHODS instead)."""

    def decorate(cls: type[Method]) -> type[Method]:
        if name in _BUILTIN and _BUILTIN[name] is not cls:
            raise ValueError(f"method {name!r} is registered twice")
        cls.name = name
        check_config_declaration(cls)
        _BUILTIN[name] = cls
        return cls

    return decorate


def _load_builtins() -> None:
    global _BUILTINS_LOADED
    if not _BUILTINS_LOADED:
        _BUILTINS_LOADED = True
        for name, target in BUILTIN_METHODS.items():
            register_method(name)(_import_class(target))


def _import_class(target: str) -> type[Method]:
    """The class a `"module:Class"` string names."""
    module, _, attribute = target.partition(":")
    return getattr(import_module(module), attribute)


def _plugins() -> dict[str, object]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def list_methods() -> list[str]:
    """Names of every method: built-in ones and installed plugins."""
    _load_builtins()
    return sorted(set(_BUILTIN) | set(_plugins()))


def get_method(name: str) -> Method:
    """A fresh instance of the method called `name`."""
    _load_builtins()
    if name in _BUILTIN:
        return _BUILTIN[name]()
    plugin = _plugins().get(name)
    if plugin is None:
        raise ValueError(f"unknown method {name!r}; valid methods: {', '.join(list_methods())}")
    cls = plugin.load()
    if not (isinstance(cls, type) and issubclass(cls, Method)):
        raise TypeError(f"plugin {name!r} ({plugin.value}) is not a harness Method subclass")
    cls.name = name
    check_config_declaration(cls)
    return cls()
