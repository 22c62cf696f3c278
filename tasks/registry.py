"""The task registry, split names and the seed rule.

Tasks register themselves with `@register_task("name")` (as ManiSkill's `@register_env`);
`get_task(name)` returns a shared instance and `list_tasks()` the names in registration
order, which for the built-ins is the column order of the paper's Table I.

Suites: every task belongs to one suite, "unimanual" unless `register_task(name,
suite=...)` says otherwise. The bimanual tasks (tasks/bimanual/suite.py, docs/bimanual.md)
are suite "bimanual". `list_tasks()` and the pseudo-task `all` are the unimanual suite (the
five of Table I and any plugin's), so that what Deng and BiFold train on "all tasks" and
every key made from that list keep their meaning; `list_tasks(suite=None)` names every suite.

Seed rule (train and test never overlap): every random draw of a plan comes from
`random.Random(stream_seed(task, split, seed))`, a 64-bit value hashed from all three. The
split is part of the key, so `plan("train", 7)` and `plan("si", 7)` use unrelated streams and
the integer seeds of train (0..n-1) and test (0..49) may overlap freely. On top of that the
cloth's `appearance_seed` is even for train and odd for every test split, so a training
episode's ClothSetup can never equal a test episode's, whatever the streams produce.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from typing import Protocol, TypeVar

from tasks.plan import EpisodePlan

#: Splits: `train` (demonstrations), then the three evaluation settings of Table I.
SPLITS: tuple[str, ...] = ("train", "si", "usi", "ut")
TEST_SPLITS: tuple[str, ...] = ("si", "usi", "ut")
#: Evaluation episodes per task and split in Deng et al.'s protocol (Table I's cells).
PAPER_EPISODES_PER_SPLIT = 50
#: The pseudo-task naming every registered task (multi-task training and evaluation).
ALL_TASKS = "all"
#: The pseudo-task naming every bimanual task: one two-arm model on every garment, as the
#: BiFold paper trains its bimanual model (docs/bimanual.md).
ALL_BIMANUAL_TASKS = "all_bimanual"
#: Each pseudo-task and the suite it names.
PSEUDO_TASKS = {ALL_TASKS: "unimanual", ALL_BIMANUAL_TASKS: "bimanual"}


class Task(Protocol):
    """What the harness needs from a task."""

    name: str
    cloth_kind: str

    def plan(self, split: str, seed: int) -> EpisodePlan: ...

    def describe(self) -> dict: ...


T = TypeVar("T")

#: The suites a task may belong to (see the module docstring).
SUITES: tuple[str, ...] = ("unimanual", "bimanual")
DEFAULT_SUITE = "unimanual"

_REGISTRY: dict[str, Callable[[], Task]] = {}
_INSTANCES: dict[str, Task] = {}
_SUITE: dict[str, str] = {}


def register_task(name: str, suite: str = DEFAULT_SUITE) -> Callable[[T], T]:
    """Class decorator: register a task factory (a class with a no-argument constructor)."""
    if suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r}; valid suites: {', '.join(SUITES)}")

    def deco(cls: T) -> T:
        if name in _REGISTRY:
            raise ValueError(f"task {name!r} is already registered")
        _REGISTRY[name] = cls  # type: ignore[assignment]
        _SUITE[name] = suite
        cls.name = name  # type: ignore[attr-defined]
        return cls

    return deco


def list_tasks(suite: str | None = DEFAULT_SUITE) -> list[str]:
    """Registered task names of `suite` in registration order (None: every suite)."""
    if suite is not None and suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r}; valid suites: {', '.join(SUITES)}")
    return [n for n in _REGISTRY if suite is None or _SUITE[n] == suite]


def task_suite(name: str) -> str:
    """The suite of task `name` ("unimanual" or "bimanual")."""
    get_task(name)  # a one-line error for an unknown name
    return _SUITE[name]


def get_task(name: str) -> Task:
    """The task called `name`; ValueError naming the valid choices otherwise."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown task {name!r}; valid tasks: {', '.join(_REGISTRY)}")
    if name not in _INSTANCES:
        _INSTANCES[name] = _REGISTRY[name]()
    return _INSTANCES[name]


def expand_tasks(name: str) -> tuple[str, ...]:
    """The tasks a `--task` value names: one task, or every task of a pseudo-task's suite.

    Deng et al. and BiFold train one model on all five tasks; `all` is that pseudo-task
    (the unimanual suite), and `all_bimanual` the same for the bimanual garments.
    """
    if name in PSEUDO_TASKS:
        return tuple(list_tasks(PSEUDO_TASKS[name]))
    if name not in _REGISTRY:
        raise ValueError(f"unknown task {name!r}; valid tasks: "
                         f"{', '.join([*_REGISTRY, *PSEUDO_TASKS])}")
    return (name,)


def validate_split(split: str) -> str:
    """`split` itself if valid; ValueError naming the valid splits otherwise."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(SPLITS)}")
    return split


def validate_seed(seed: int) -> int:
    """`seed` itself if it is a non-negative int (bools are rejected); ValueError otherwise."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"invalid seed {seed!r}; valid seeds: integers >= 0")
    return seed


def stream_seed(task: str, split: str, seed: int) -> int:
    """The 64-bit seed of the random stream of one (task, split, seed) episode.

    SHA-256 rather than `hash()`, which is salted per process for strings.
    """
    key = f"fold-harness/tasks/v1/{task}/{validate_split(split)}/{validate_seed(seed)}"
    return int.from_bytes(hashlib.sha256(key.encode("utf-8")).digest()[:8], "big")


def appearance_seed(split: str, draw: int) -> int:
    """Train appearance seeds are even, test ones odd (see the module docstring)."""
    return 2 * draw + (0 if validate_split(split) == "train" else 1)
