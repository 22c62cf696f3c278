"""The built-in methods are named in the registry as strings and imported on first lookup
(harness/methods/registry.py), so the registry imports none of them and they none of it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from harness.methods.base import Method
from harness.methods.registry import BUILTIN_METHODS, get_method, list_methods

ROOT = Path(__file__).resolve().parents[2]
BUILTIN_MODULES = [target.partition(":")[0] for target in BUILTIN_METHODS.values()]


def test_importing_the_registry_imports_no_builtin_method():
    code = ("import sys, harness.methods.registry as r; "
            f"print(sorted(m for m in {BUILTIN_MODULES!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    assert out.strip() == "[]"


def test_builtins_load_on_first_lookup_under_their_names():
    assert set(BUILTIN_METHODS) <= set(list_methods())
    for name in BUILTIN_METHODS:
        method = get_method(name)
        assert isinstance(method, Method) and method.name == name


def test_no_builtin_method_module_imports_the_registry():
    for module in BUILTIN_MODULES:
        text = (ROOT / (module.replace(".", "/") + ".py")).read_text(encoding="utf-8")
        assert "harness.methods.registry import" not in text, module
        assert "import harness.methods.registry" not in text, module
