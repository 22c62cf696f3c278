"""What is evaluated: the task registry, episode plans, splits and instruction language.

Pure data and logic (stdlib only): no physics, no torch, nothing from `harness`.

    from tasks import get_task, list_tasks, SPLITS
    plan = get_task("corner").plan("ut", seed=3)   # -> tasks.plan.EpisodePlan

Importing the package registers the five built-in unimanual tasks (tasks.unimanual), then
the bimanual suite (tasks.bimanual.suite, docs/bimanual.md).
"""

from tasks import unimanual as _unimanual  # noqa: F401  (registers the built-in tasks)
from tasks.bimanual import suite as _bimanual  # noqa: F401  (registers the bimanual suite)
from tasks.plan import ArmPlan, BimanualStepPlan, ClothSetup, EpisodePlan, StepPlan
from tasks.registry import (
    ALL_BIMANUAL_TASKS,
    ALL_TASKS,
    PSEUDO_TASKS,
    SPLITS,
    SUITES,
    TEST_SPLITS,
    Task,
    expand_tasks,
    get_task,
    list_tasks,
    register_task,
    stream_seed,
    task_suite,
    validate_split,
)

__all__ = [
    "ALL_BIMANUAL_TASKS",
    "ALL_TASKS",
    "PSEUDO_TASKS",
    "SPLITS",
    "SUITES",
    "TEST_SPLITS",
    "ArmPlan",
    "BimanualStepPlan",
    "ClothSetup",
    "EpisodePlan",
    "StepPlan",
    "Task",
    "expand_tasks",
    "get_task",
    "list_tasks",
    "register_task",
    "stream_seed",
    "task_suite",
    "validate_split",
]
