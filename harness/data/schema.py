"""Names and version of the on-disk layout (see harness/data/__init__.py for the schema)."""

from __future__ import annotations

FORMAT = "fold-harness-demos"
FORMAT_VERSION = 2  # 2: the root attributes carry a checksum manifest of every file
EPISODES_GROUP = "episodes"
EPISODE_ATTRS = ("task", "subtask", "split", "seed", "instructions", "step_subtasks",
                 "cloth", "camera")


def episode_key(index: int) -> str:
    """Group name of episode `index` (zero-padded, so names sort in episode order)."""
    return f"{index:06d}"
