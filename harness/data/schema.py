"""Names and version of the on-disk layout (see harness/data/__init__.py for the schema)."""

from __future__ import annotations

FORMAT = "fold-harness-demos"
# 2: the root attributes carry a checksum manifest of every file
# 3: every step of the plan (step index, training flag), both arms (idle arm marked), the
#    final frame; the root index lists each episode's training steps
FORMAT_VERSION = 3
EPISODES_GROUP = "episodes"
EPISODE_ATTRS = ("task", "subtask", "split", "seed", "instructions", "step_subtasks",
                 "step_indices", "training", "cloth", "camera")


def episode_key(index: int) -> str:
    """Group name of episode `index` (zero-padded, so names sort in episode order)."""
    return f"{index:06d}"
