"""The bimanual tasks: BiFold's kind of two-arm (and one-arm) folds on our garments.

An episode is one route of `tasks.bimanual.routes` (e.g. both sleeves together, or one after
the other; then the T-shirt in half bottom to top with both arms on the hem), drawn from the
episode's stream. Each step's instruction is annotated the paper's way
(`tasks.bimanual.annotate`): the semantic locations of each arm's pick and place
(`tasks.bimanual.keypoints`), Algorithm 1, a template of the paper's tables, " only using
the {left/right} arm" on a one-arm step.

Splits, as in the unimanual tasks (tasks/unimanual.py):

* an unseen task is a semantic location pair (pick location, place location of the
  annotation) held out of training, `HELD_OUT[kind]`; a step with that pair is a held-out
  step (`unseen_subtask`), wherever it occurs in a route;
* si / usi draw a route with no held-out step, ut a route with one; the method performs
  the seen steps in si / usi and only the held-out ones in ut, the oracle the others;
  train draws from every route (held-out steps performed by the oracle, never trained on);
* usi takes the unseen side of the templates where the table has one (sleeves, folds); the
  refinement table is the paper's own and has none, so a refinement reads a seen template
  there (`seen_template` says which).

The cloth is drawn as in tasks/cloth.py (size, rotation, shift in train only, appearance),
with rotations within +-30 degrees: the semantic locations are the garment's own (the
paper's NOCS), and within that range they still read as the image's directions.
"""

from __future__ import annotations

import random
from typing import Any

from tasks.bimanual.annotate import Annotation, annotate
from tasks.bimanual.keypoints import keypoint_uv, place_uv, uv_location
from tasks.bimanual.routes import ROUTES, Move, Route, Step
from tasks.bimanual.templates import template_set
from tasks.cloth import draw_cloth
from tasks.plan import ArmPlan, BimanualStepPlan, EpisodePlan
from tasks.registry import (
    register_task,
    stream_seed,
    validate_seed,
    validate_split,
)
from tasks.unimanual import method_acts

#: Held-out (pick, place) location pairs per cloth kind: the unseen tasks of `ut`.
HELD_OUT: dict[str, frozenset[tuple[str, str]]] = {
    "tshirt": frozenset({("top", "bottom")}),
    "trousers": frozenset({("right", "left")}),
    "skirt": frozenset({("bottom", "top")}),
    "top": frozenset({("right", "left")}),
    "rectangle": frozenset({("top", "bottom")}),
}

ROTATION_DEG = (-30.0, 30.0)
LIFT_HEIGHT_M = 0.125  # Deng's T-shirt and Half lift height (tasks/data/deng_task_protocol.json)
SPEED_SCALE = 1.0  # the simulator's default gripper speed


def _locations(kind: str, move: Move | None):
    if move is None:
        return None, None
    pick, target, gamma = move
    return (uv_location(kind, keypoint_uv(kind, pick)),
            uv_location(kind, place_uv(kind, pick, target, gamma)))


def annotate_step(kind: str, step: Step, rng: random.Random, pool: str) -> Annotation:
    """The paper's annotation of one step from its arms' template points."""
    (lp, lq), (rp, rq) = _locations(kind, step[0]), _locations(kind, step[1])
    return annotate(kind, lp, rp, lq, rq, rng, pool)


def step_pair(annotation: Annotation) -> tuple[str, str]:
    """The (pick, place) location pair of an annotation (a sleeve step: its sleeve, "")."""
    place = annotation.place.location if annotation.place is not None else ""
    return annotation.pick.location, place


def subtask_name(annotation: Annotation) -> str:
    pick, place = step_pair(annotation)
    return f"{pick} sleeve" if annotation.kind == "sleeves" else f"{pick} -> {place}"


class BimanualTask:
    """A bimanual task on one cloth kind; `name` is set by `register_task`."""

    name: str
    cloth_kind: str

    @property
    def routes(self) -> tuple[Route, ...]:
        return ROUTES[self.cloth_kind]

    @property
    def held_out(self) -> frozenset[tuple[str, str]]:
        return HELD_OUT[self.cloth_kind]

    def held_out_route(self, route: Route) -> bool:
        """Whether a route has a held-out step (annotations do not depend on the draw)."""
        rng = random.Random(0)
        return any(step_pair(annotate_step(self.cloth_kind, s, rng, "paper")) in self.held_out
                   for s in route[1])

    def route_choices(self, split: str) -> list[Route]:
        """ut: the routes with a held-out step; si / usi: the others; train: all."""
        if split == "train":
            return list(self.routes)
        return [r for r in self.routes if self.held_out_route(r) == (split == "ut")]

    def _subtasks(self, held_out: bool) -> tuple[str, ...]:
        rng = random.Random(0)
        names = {}
        for _, steps in self.routes:
            for s in steps:
                a = annotate_step(self.cloth_kind, s, rng, "paper")
                if (step_pair(a) in self.held_out) == held_out:
                    names[subtask_name(a)] = None
        return tuple(names)

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "suite": "bimanual", "cloth": self.cloth_kind,
                "steps": max(len(r[1]) for r in self.routes),
                "routes": len(self.routes),
                "seen_subtasks": list(self._subtasks(False)),
                "unseen_subtasks": list(self._subtasks(True)),
                "held_out_pairs": sorted(f"{a} -> {b}" for a, b in self.held_out)}

    def plan(self, split: str, seed: int) -> EpisodePlan:
        """The episode of `seed` in `split`, drawn from its own stream (tasks.registry)."""
        validate_split(split)
        validate_seed(seed)
        rng = random.Random(stream_seed(self.name, split, seed))
        cloth = draw_cloth(rng, self.cloth_kind, split, ROTATION_DEG)
        choices = self.route_choices(split)
        _, route_steps = choices[rng.randrange(len(choices))]
        steps = tuple(self._step(i, s, rng, split) for i, s in enumerate(route_steps))
        tested = dict.fromkeys(s.subtask for s in steps if s.method_acts)
        return EpisodePlan(task=self.name, split=split, seed=seed, subtask="+".join(tested),
                           cloth=cloth, steps=steps)

    def _step(self, index: int, step: Step, rng: random.Random, split: str
              ) -> BimanualStepPlan:
        kind = self.cloth_kind
        probe = annotate_step(kind, step, random.Random(0), "seen")
        seen = split != "usi" or not template_set(probe.kind).unseen
        a = annotate_step(kind, step, rng, "seen" if seen else "unseen")
        unseen = step_pair(a) in self.held_out
        left_arm, right_arm = (None if m is None else ArmPlan(*m) for m in step)
        pick, place = step_pair(a)
        return BimanualStepPlan(
            index=index, instruction=a.instruction, left=left_arm, right=right_arm,
            lift_height_m=LIFT_HEIGHT_M, speed_scale=SPEED_SCALE,
            method_acts=method_acts(split, unseen), subtask=subtask_name(a),
            seen_template=seen, primitive="one_arm" if a.arm else "bimanual",
            unseen_subtask=unseen, pick_location=pick, place_location=place,
            template_kind=a.kind)


@register_task("bimanual_tshirt", suite="bimanual")
class BimanualTshirt(BimanualTask):
    cloth_kind = "tshirt"


@register_task("bimanual_trousers", suite="bimanual")
class BimanualTrousers(BimanualTask):
    cloth_kind = "trousers"


@register_task("bimanual_skirt", suite="bimanual")
class BimanualSkirt(BimanualTask):
    cloth_kind = "skirt"


@register_task("bimanual_top", suite="bimanual")
class BimanualTop(BimanualTask):
    cloth_kind = "top"


@register_task("bimanual_towel", suite="bimanual")
class BimanualTowel(BimanualTask):
    cloth_kind = "rectangle"
