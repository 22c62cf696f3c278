"""Filling instruction templates with direction words.

Templates use `str.format` fields (`{which}`, `{which1}`, `{which2}`); some have none (the
T-shirt hem and trousers waist templates). Filling is strict: a missing or extra word is a
bug in a task definition, not a user error, so it raises instead of leaving "{which}" in an
instruction a model would then be trained or tested on.
"""

from __future__ import annotations

import random
import re
import string
from collections.abc import Mapping, Sequence

_FIELD_RE = re.compile(r"[{}]")


def template_fields(template: str) -> tuple[str, ...]:
    """The distinct field names of a template, in order of first appearance."""
    names: list[str] = []
    for _, field, _, _ in string.Formatter().parse(template):
        if field is not None and field not in names:
            names.append(field)
    return tuple(names)


def fill(template: str, words: Mapping[str, str]) -> str:
    """Fill `template` with exactly the fields it names; the result has no braces left."""
    fields = set(template_fields(template))
    given = {k for k, v in words.items() if v is not None}
    if fields - given:
        raise KeyError(f"template {template!r} needs {sorted(fields - given)}")
    text = template.format(**{k: words[k] for k in fields})
    if _FIELD_RE.search(text):
        raise ValueError(f"instruction {text!r} still contains a brace")
    return text


def choose(rng: random.Random, options: Sequence[str]) -> str:
    """One option, from the episode's stream (kept in one place so draws stay ordered)."""
    if not options:
        raise ValueError("nothing to choose from")
    return options[rng.randrange(len(options))]
