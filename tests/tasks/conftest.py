"""Shared fixtures for the tasks tests: a cache of plans and a template matcher."""

from __future__ import annotations

import re
from collections.abc import Callable

import pytest

from tasks import SPLITS, EpisodePlan, get_task, list_tasks

N_SEEDS = 200


@pytest.fixture(scope="session")
def plans() -> dict[tuple[str, str], list[EpisodePlan]]:
    """Plans for every task x split and seeds 0..N_SEEDS-1, built once."""
    return {
        (name, split): [get_task(name).plan(split, seed) for seed in range(N_SEEDS)]
        for name in list_tasks()
        for split in SPLITS
    }


def template_regex(template: str, words: tuple[str, ...]) -> re.Pattern[str]:
    """A regex matching the template filled with `words`, one named group per field."""
    alternatives = "|".join(re.escape(w) for w in sorted(words, key=len, reverse=True))
    parts = re.split(r"\{(\w+)\}", template)
    out = []
    for i, part in enumerate(parts):
        out.append(re.escape(part) if i % 2 == 0 else f"(?P<{part}>{alternatives})")
    return re.compile("".join(out) + r"\Z")


def _match(name: str, text: str, templates: tuple[str, ...]) -> dict[str, str] | None:
    vocabulary = get_task(name).protocol["position_templates"]  # type: ignore[attr-defined]
    words = tuple(w for ws in vocabulary.values() for w in ws)
    for t in templates:
        m = template_regex(t, words).match(text)
        if m:
            return m.groupdict()
    return None


@pytest.fixture(scope="session")
def match_template() -> Callable[[str, str, tuple[str, ...]], dict[str, str] | None]:
    """match_template(task, text, templates) -> the fields' direction words, or None."""
    return _match
