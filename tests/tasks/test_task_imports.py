"""`tasks` stays pure: importing and planning loads no harness, numpy, torch or simulator."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FORBIDDEN = ("harness", "baselines", "numpy", "torch", "pybullet", "mujoco", "zarr", "PIL")


def test_import_and_plan_load_nothing_heavy() -> None:
    code = (
        "import json, sys, tasks\n"
        "for n in tasks.list_tasks():\n"
        "    for s in tasks.SPLITS:\n"
        "        tasks.get_task(n).plan(s, 0)\n"
        "print(json.dumps(sorted(sys.modules)))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO
    ).stdout
    loaded = json.loads(out)
    bad = [m for m in loaded if m.split(".")[0] in FORBIDDEN]
    assert not bad, bad


def test_no_forbidden_imports_in_source() -> None:
    for path in (REPO / "tasks").rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            for name in names:
                assert name.split(".")[0] not in FORBIDDEN, (path, name)
