"""Method registry: built-ins by decorator, third-party packages by entry point.

A plugin package declares, in its own pyproject.toml,

    [project.entry-points."harness.methods"]
    my_method = "my_package.module:MyMethod"

and `harness list` / `harness eval --method my_method` find it with no edit here.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import entry_points

from harness.methods.base import Method
from harness.methods.config import check_config_declaration

ENTRY_POINT_GROUP = "harness.methods"

_BUILTIN: dict[str, type[Method]] = {}
_BUILTINS_LOADED = False


def register_method(name: str) -> Callable[[type[Method]], type[Method]]:
    """Class decorator registering a built-in method under `name`."""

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
        import harness.methods.noop
        import harness.methods.oracle
        import harness.methods.random_policy  # noqa: F401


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
