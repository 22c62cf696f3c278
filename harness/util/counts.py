"""The one check of the counts a user gives (`--episodes`, `--workers`, `--seed`)."""

from __future__ import annotations


def require_positive(**counts: int) -> None:
    """ValueError naming the first count below 1: 0 episodes once printed `0 steps` with
    rc 0, and 0 workers silently meant one per CPU."""
    for name, value in counts.items():
        if value < 1:
            raise ValueError(f"--{name} must be at least 1, got {value}")


def require_at_most(limit: int, **counts: int) -> None:
    """ValueError naming the first count above `limit`."""
    for name, value in counts.items():
        if value > limit:
            raise ValueError(f"--{name} must be at most {limit}, got {value}")


def require_seed(seed: int) -> None:
    """ValueError for a seed that names no episode: seeds are integers >= 0."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {seed!r}")
