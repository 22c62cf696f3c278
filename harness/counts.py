"""The one check of the counts a user gives (`--episodes`, `--workers`)."""

from __future__ import annotations


def require_positive(**counts: int) -> None:
    """ValueError naming the first count below 1: 0 episodes once printed `0 steps` with
    rc 0, and 0 workers silently meant one per CPU."""
    for name, value in counts.items():
        if value < 1:
            raise ValueError(f"--{name} must be at least 1, got {value}")
