"""The benchmark protocol of Deng et al. as data, loaded once and cleaned of its known flaws.

The protocol file (`tasks/data/deng_task_protocol.json`, keyed by their class names) is the
single source of templates, direction words, keypoint maps, gammas, speeds and lift heights.
Its top-level `source` entry is provenance, not a task: `protocol_source()` returns it and
every other function here sees the five task entries only (where the data comes from, under
which licence, and what we change: `tasks/data/README.md`).
This module reads it through `importlib.resources` (so it works from a wheel) and fixes two
things before any task sees a template list:

* Exact duplicates inside one list (CornerFold's seen list holds 16 entries but only 10
  distinct ones; TshirtFold's unseen sleeve list repeats "...to the centerline of the shirt.")
  are harmless for Deng's `random.choice` but would silently re-weight the choice. We keep the
  first occurrence, in file order, so the cleaned lists are deterministic.
* Template leaks: a template that is in both the seen and the unseen list of a task. Such a
  template trains the model on an "unseen" instruction, so `usi` would partly measure seen
  language. Deng's CornerFold lists "Create a fold from the {which} corner of the fabric
  towards the center." as both seen and unseen. We drop the leaked template from the *unseen*
  list: training data (and therefore published numbers) saw it, so it cannot be unseen. The
  comparison is case- and whitespace-insensitive and is made against *every* seen list of
  the task (all families), so a leak across families would be caught too. In the shipped file
  this is the only exact leak; near-paraphrases that differ by one word ("to the middle" vs
  "to the center") are the intended unseen paraphrases and are kept.
"""

from __future__ import annotations

import copy
import functools
import json
from dataclasses import dataclass
from importlib import resources
from typing import Any

PROTOCOL_FILE = "deng_task_protocol.json"

#: Our task names -> the protocol's class names.
PROTOCOL_KEYS: dict[str, str] = {
    "corner": "CornerFold",
    "triangle": "TriangleFold",
    "half": "StraightFold",
    "tshirt": "TshirtFold",
    "trousers": "TrousersFold",
}

#: The speed the protocol's speeds are relative to (SoftGym picker, metres per sub-step).
REFERENCE_SPEED = 0.005


@dataclass(frozen=True)
class TemplateSet:
    """One family of instruction templates of a task after cleaning.

    `family` is the suffix of the protocol keys: "" for a task with one family
    (`seen_lang_templates`), "1"/"2" for tasks with two (`seen_lang_templates1`, ...).
    """

    family: str
    seen: tuple[str, ...]
    unseen: tuple[str, ...]
    leaks_removed: tuple[str, ...]  # dropped from `unseen` because they are also seen
    duplicates_removed: tuple[str, ...]  # exact repeats dropped (from either list)


#: The top-level key of the protocol file that holds its provenance rather than a task.
SOURCE_KEY = "source"


@functools.cache
def _file() -> dict[str, Any]:
    text = resources.files("tasks").joinpath("data", PROTOCOL_FILE).read_text(encoding="utf-8")
    return json.loads(text)


@functools.cache
def _raw() -> dict[str, Any]:
    return {key: entry for key, entry in _file().items() if key != SOURCE_KEY}


def protocol_source() -> dict[str, Any]:
    """The provenance entry of the protocol file (repositories, commits, licences), deep-copied."""
    return copy.deepcopy(_file()[SOURCE_KEY])


def raw_protocol() -> dict[str, Any]:
    """The task entries of the protocol file, parsed (a deep copy: callers cannot corrupt it)."""
    return copy.deepcopy(_raw())


def task_protocol(key: str) -> dict[str, Any]:
    """The raw entry of one protocol class (e.g. "CornerFold"), deep-copied."""
    data = _raw()
    if key not in data:
        raise ValueError(f"unknown protocol task {key!r}; valid: {', '.join(sorted(data))}")
    return copy.deepcopy(data[key])


def _norm(template: str) -> str:
    return " ".join(template.split()).casefold()


def _dedupe(items: list[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    kept: list[str] = []
    dropped: list[str] = []
    seen_norm: set[str] = set()
    for item in items:
        n = _norm(item)
        if n in seen_norm:
            dropped.append(item)
        else:
            seen_norm.add(n)
            kept.append(item)
    return tuple(kept), tuple(dropped)


def template_families(key: str) -> tuple[str, ...]:
    """The template family suffixes of a protocol class, in sorted order ("" or "1", "2")."""
    entry = _raw()[key]
    prefix = "seen_lang_templates"
    return tuple(sorted(k[len(prefix) :] for k in entry if k.startswith(prefix)))


@functools.cache
def template_sets(key: str) -> dict[str, TemplateSet]:
    """Cleaned template families of a protocol class: deduplicated, unseen minus leaks."""
    entry = _raw()[key]
    families = template_families(key)
    all_seen_norm = {
        _norm(t) for fam in families for t in entry[f"seen_lang_templates{fam}"]
    }
    out: dict[str, TemplateSet] = {}
    for fam in families:
        seen, seen_dups = _dedupe(list(entry[f"seen_lang_templates{fam}"]))
        unseen_all, unseen_dups = _dedupe(list(entry[f"unseen_lang_templates{fam}"]))
        unseen = tuple(t for t in unseen_all if _norm(t) not in all_seen_norm)
        leaks = tuple(t for t in unseen_all if _norm(t) in all_seen_norm)
        if not seen or not unseen:
            raise ValueError(f"{key} family {fam!r}: a template list is empty after cleaning")
        out[fam] = TemplateSet(fam, seen, unseen, leaks, seen_dups + unseen_dups)
    return out


def speed_scale(key: str) -> float:
    """Picker speed of a task relative to the simulator's default.

    Deng's protocol gives pick, move and place speeds; only Half differs between them
    (0.006 / 0.006 / 0.005). A StepPlan carries one scale, so we take the move speed: the
    carrying motion dominates the duration and the dragging of the cloth.
    """
    return _raw()[key]["move_speed"] / REFERENCE_SPEED
