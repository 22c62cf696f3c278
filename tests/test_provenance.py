"""Provenance, licence and citation: what the package ships and what its docs claim.

* LICENSE is MIT and carries the third-party notice of the protocol data;
* the protocol JSON names its sources (both repositories, with commits) and the loader keeps
  that entry out of the tasks;
* CITATION.cff is valid YAML with the fields CFF requires;
* the README cites the five works, and docs/licences.md lists the dependencies' licences as
  pip reports them (`pip inspect`: the metadata `pip show` prints);
* a real sdist and wheel, built from a copy of the tree, contain LICENSE (and the sdist
  CITATION.cff).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tarfile
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

from tasks.protocol_data import PROTOCOL_KEYS, protocol_source, raw_protocol, task_protocol

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
SHA = re.compile(r"^[0-9a-f]{40}$")


def test_license_is_mit_with_the_protocol_notice() -> None:
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License\n")
    assert "Permission is hereby granted, free of charge" in text
    # The notice under which tasks/data/deng_task_protocol.json is redistributed.
    assert "Copyright (c) 2025 Oriol Barbany" in text


def test_pyproject_declares_the_licence_file() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert project["license"] == "MIT"
    assert "LICENSE" in project["license-files"]


def test_protocol_json_names_both_sources_with_commits() -> None:
    raw = json.loads((ROOT / "tasks/data/deng_task_protocol.json").read_text(encoding="utf-8"))
    assert raw["source"] == protocol_source()
    repos = {entry["repository"]: entry for entry in raw["source"]["transcribed_from"]}
    deng = repos["https://github.com/dengyh16code/language_deformable"]
    bifold = repos["https://github.com/Barbany/bifold"]
    assert deng["path"] == "Policy/demonstrator.py"
    assert bifold["path"] == "bifold/env/softgym_demonstrators.py"
    for entry in (deng, bifold):
        assert SHA.match(entry["commit"]), entry
    assert "MIT" in bifold["licence"] and "Oriol Barbany" in bifold["licence"]
    assert "no licence" in deng["licence"]
    assert "ICRA 2024" in raw["source"]["protocol"]


def test_the_source_entry_is_not_a_task() -> None:
    assert set(raw_protocol()) == set(PROTOCOL_KEYS.values())
    with pytest.raises(ValueError, match="unknown protocol task"):
        task_protocol("source")


def test_data_readme_names_the_sources_and_the_changes() -> None:
    text = (ROOT / "tasks/data/README.md").read_text(encoding="utf-8")
    for entry in protocol_source()["transcribed_from"]:
        assert entry["commit"] in text and entry["path"] in text
    assert "Copyright (c) 2025 Oriol Barbany" in text
    flat = " ".join(text.split())
    assert "Create a fold from the {which} corner of the fabric towards the center." in flat
    assert "10 distinct" in text


def test_citation_cff() -> None:
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"].startswith("1.2")
    assert cff["title"] and cff["message"] and cff["authors"]
    assert cff["license"] == "MIT"
    titles = " ".join(ref["title"] for ref in cff["references"])
    for work in ("BiFold", "Graph Dynamics", "CLIPort", "Foldsformer", "SoftGym"):
        assert work in titles


@pytest.mark.parametrize(
    ("key", "title"),
    [
        ("barbany2025bifold", "BiFold: Bimanual Cloth Folding with Language Guidance"),
        ("deng2024language", "Learning Language-Conditioned Deformable Object Manipulation"),
        ("shridhar2021cliport", "CLIPort: What and Where Pathways for Robotic Manipulation"),
        ("mo2023foldsformer", "Foldsformer: Learning Sequential Multi-Step Cloth Manipulation"),
        ("lin2021softgym", "SoftGym: Benchmarking Deep Reinforcement Learning"),
    ],
)
def test_readme_cites(key: str, title: str) -> None:
    citing = README.split("\n## Citing\n", 1)[1]
    entry = re.search(r"@\w+\{" + key + r",.*?\n\}", citing, re.S)
    assert entry, key
    assert title in entry.group(0)


def _licence_table() -> dict[str, str]:
    section = (ROOT / "docs" / "licences.md").read_text(encoding="utf-8")
    rows = {}
    for line in section.splitlines():
        m = re.match(r"\| `([A-Za-z0-9_.-]+)` \| [^|]* \| ([^|]+) \|", line)
        if m:
            rows[m.group(1)] = m.group(2).strip()
    return rows


def _pip_reported(names: list[str]) -> dict[str, str]:
    """{name: licence} as pip reports it, from one `pip inspect`: the metadata that `pip show`
    prints (the first line of its License field). `pip show` also works out each package's
    reverse dependencies by parsing every installed distribution's requirements, a minute
    for these twenty on 2 busy cores, where `pip inspect` takes seconds."""
    out = subprocess.run(
        [sys.executable, "-m", "pip", "inspect", "--local"],
        capture_output=True, text=True, check=True, timeout=600,
    ).stdout
    wanted = {name.lower() for name in names}
    reported = {}
    for dist in json.loads(out)["installed"]:
        fields = dist["metadata"]
        if fields["name"].lower() not in wanted:
            continue
        name = metadata.metadata(fields["name"])["Name"]
        text = fields.get("license_expression") or fields.get("license") or ""
        licence = next(iter(text.strip().splitlines()), "").strip()
        meta = metadata.metadata(name)
        classifiers = [c.split(" :: ")[-1] for c in meta.get_all("Classifier") or []
                       if c.startswith("License ::")]
        # Older pips leave License-Expression out of what they report; read it here, and
        # where a package declares neither, its licence classifier.
        reported[name.lower()] = (licence or meta.get("License-Expression", "")
                                  or "; ".join(classifiers))
    return reported


def test_dependency_licences_match_what_pip_reports() -> None:
    table = _licence_table()
    runtime = {re.split(r"[<>=!~ \[]", d)[0].lower() for d in metadata.requires("fold-harness")
               if "extra ==" not in d}
    assert runtime <= set(table), f"runtime dependencies missing from the table: {runtime}"
    installed = []
    for name in table:
        try:
            metadata.distribution(name)
        except metadata.PackageNotFoundError:
            continue
        installed.append(name)
    assert runtime <= set(installed)
    reported = _pip_reported(installed)
    mismatches = {
        name: (table[name], reported.get(name.lower()))
        for name in installed
        if table[name].casefold() != (reported.get(name.lower()) or "").casefold()
    }
    assert not mismatches, f"docs/licences.md (table, pip): {mismatches}"


def test_sdist_and_wheel_ship_the_licence(tmp_path: Path) -> None:
    """Builds both archives with the installed setuptools from a copy of what they package."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE", "CITATION.cff", "MANIFEST.in"):
        if (ROOT / name).exists():
            shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for package in ("harness", "tasks", "baselines"):
        shutil.copytree(ROOT / package, src / package, ignore=ignore)
    dist = tmp_path / "dist"
    build = (
        "import sys, setuptools.build_meta as b; out = sys.argv[1];"  # build_* rewrite sys.argv
        "b.build_sdist(out); b.build_wheel(out)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", build, str(dist)],
        cwd=src, capture_output=True, text=True, check=False, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (sdist,) = dist.glob("*.tar.gz")
    (wheel,) = dist.glob("*.whl")
    with tarfile.open(sdist) as tar:
        top = {Path(n).relative_to(Path(n).parts[0]).as_posix() for n in tar.getnames()}
    assert {"LICENSE", "CITATION.cff", "tasks/data/README.md"} <= top
    with zipfile.ZipFile(wheel) as whl:
        names = whl.namelist()
        meta = whl.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
        licence = next(n for n in names if n.endswith(".dist-info/licenses/LICENSE"))
        assert "Copyright (c) 2025 Oriol Barbany" in whl.read(licence).decode()
        protocol = json.loads(whl.read("tasks/data/deng_task_protocol.json"))
    assert "License-Expression: MIT" in meta and "License-File: LICENSE" in meta
    assert "source" in protocol
