"""The do-nothing floor: pick a cloth pixel and place it on the same pixel.

The metric averages over every vertex, so a step that moves a small part of the cloth
(a corner fold moves about an eighth of it) can stay under the 12.5 mm threshold when the
method does nothing at all. `noop` measures that floor; the README shows it beside every
table (see "What success means here").
"""

from __future__ import annotations

from typing import Any

from harness.methods.base import Method, Policy
from harness.methods.config import NoConfig
from harness.methods.random_policy import SeededPolicy
from harness.types import Action, Observation


class NoopPolicy(SeededPolicy):
    """Grasp a seeded random cloth pixel and put it back where it was."""

    def act(self, observation: Observation) -> Action:
        h, w = observation.mask.shape
        pixel = self.mask_pixel(observation.mask) or (w / 2.0, h / 2.0)
        return Action.single(pixel, pixel)


class Noop(Method):
    name = "noop"  # its key in harness/methods/registry.py BUILTIN_METHODS
    description = "the floor: picks a cloth pixel and places it on the same pixel"
    config_class = NoConfig

    def build(self, config: dict[str, Any], seed: int) -> Policy:
        if config:
            raise ValueError(f"unknown noop config {sorted(config)}; noop takes no options")
        return NoopPolicy(seed)
