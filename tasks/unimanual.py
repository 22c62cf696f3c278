"""The five unimanual tasks of Deng et al.'s benchmark (Table I of the BiFold paper).

Each task is protocol data (tasks/data/deng_task_protocol.json) plus the little logic that
turns it into an episode: which sub-task, which order, which template and direction word.
Every step is ONE single-arm pick-and-place; a protocol "multi" primitive is two sequential
single-arm steps and is kept only as a label.

Which steps the method performs (Deng's evaluation script, which BiFold follows): every step
carries the protocol's unseen flag (`StepPlan.unseen_subtask`), set where the step belongs to
a held-out sub-task.

* si / usi: the method performs the seen steps, the oracle the held-out ones;
* ut: the method performs only the held-out steps, the oracle all others;
* train: the oracle performs every step; the unflagged steps are the demonstrations
  (Deng's dataset builder drops flagged steps). Where the sub-task is a choice (Triangle,
  Half, Trousers), train draws from every choice, the held-out ones included, as Deng's
  demonstration generator does: a held-out Trousers "right" episode still teaches its
  unflagged waist-to-hem step, and a held-out Triangle pair teaches nothing but still counts
  as one of the n demonstrations (docs/protocol.md, "Training data").

Per task (the sub-task vocabulary is the protocol's):

* corner: all four corners to the centre (keypoint 4) in shuffled order, gamma 0.9. Held out:
  bottom_right. si/usi: the three other corners are the method's, bottom_right the oracle's;
  ut: only the bottom_right step is the method's.
* triangle: an ordered corner pair, each corner to its diagonal opposite, gamma 1.0. Held
  out: the pairs (top_right, bottom_right) and (bottom_right, top_right). si/usi draw a seen
  pair, ut a held-out one; the method performs both steps in every split. Each step's
  template family (1: corner only, 2: corner and target corner) is a fair coin, as in Deng.
* half: see `HalfFold`.
* tshirt: both sleeves in random order (left 2->3, right 5->4, gamma 1.0), then the hem up
  (6->0, 7->1, gamma 1.1). Held out: the left sleeve. si/usi: right sleeve and hem steps are
  the method's, the left sleeve the oracle's; ut: only the left sleeve step is the method's.
* trousers: one leg over the other (left: 0->3, 4->7; right: 3->0, 7->4), then waist to hem
  (left: 2->6, right: 1->5), gamma 1.0. Held out: "right". si/usi: the left fold, all three
  steps the method's; ut: the right fold, the two leg steps the method's and the waist step
  the oracle's (Deng's flags are [1, 1, 0]).

Direction words are in the image frame (see tasks.frames). Squares and garments are never
rotated past 45 degrees, so their canonical labels hold; the rectangle uses the protocol's
three angle modes. Garment keypoints are ours to define on our meshes: the names assume
T-shirt 0/2/3/6 (shoulder, sleeve tip, inner point, hem corner) and trousers 0/1 and 4/5 on
the image-left (-x) side of the unrotated garment, the others on the right.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Any

from tasks.cloth import draw_cloth
from tasks.frames import EDGE_LABELS, grid_keypoint_for, quarter_turns, rectangle_mode
from tasks.language import choose, fill
from tasks.plan import ClothSetup, EpisodePlan, StepPlan
from tasks.protocol_data import (
    PROTOCOL_KEYS,
    TemplateSet,
    speed_scale,
    task_protocol,
    template_sets,
)
from tasks.registry import register_task, stream_seed, validate_seed, validate_split


def method_acts(split: str, unseen_subtask: bool) -> bool:
    """Deng's rule: ut tests the held-out steps only, every other split the seen ones."""
    return unseen_subtask if split == "ut" else not unseen_subtask


@dataclass(frozen=True)
class StepDraft:
    """A step before the task-wide constants (gamma, lift, speed) are attached."""

    pick: int
    place: int
    subtask: str
    unseen: bool
    instruction: str
    seen_template: bool


class UnimanualTask:
    """Shared machinery: protocol constants, the episode stream, templates and assembly.

    Subclasses set `cloth_kind` and implement `draw_steps`. `name` is set by
    `register_task`; the protocol entry is looked up from it.
    """

    name: str
    cloth_kind: str
    protocol_key: str = ""  # defaults to PROTOCOL_KEYS[name]; set it to reuse an entry

    def __init__(self) -> None:
        self.protocol_key = self.protocol_key or PROTOCOL_KEYS[self.name]
        self.protocol: dict[str, Any] = task_protocol(self.protocol_key)
        self.templates: dict[str, TemplateSet] = template_sets(self.protocol_key)
        self.gammas: tuple[float, ...] = tuple(float(g) for g in self.protocol["gammas"])
        self.primitives: tuple[str, ...] = tuple(self.protocol["primitives"])
        self.lift_height_m = float(self.protocol["lift_height"])
        self.speed_scale = speed_scale(self.protocol_key)

    # -- description -------------------------------------------------------------------------

    @property
    def num_steps(self) -> int:
        return len(self.gammas)

    @property
    def seen_subtasks(self) -> tuple[str, ...]:
        return tuple(self._subtask_name(t) for t in self.protocol["seen_tasks"])

    @property
    def unseen_subtasks(self) -> tuple[str, ...]:
        return tuple(self._subtask_name(t) for t in self.protocol["unseen_tasks"])

    @staticmethod
    def _subtask_name(t: str | list[str]) -> str:
        return t if isinstance(t, str) else "+".join(t)

    def describe(self) -> dict[str, Any]:
        """A JSON-serialisable summary (for `harness list` and result files)."""
        return {
            "name": self.name,
            "protocol": self.protocol_key,
            "cloth": self.cloth_kind,
            "steps": self.num_steps,
            "gammas": list(self.gammas),
            "seen_subtasks": list(self.seen_subtasks),
            "unseen_subtasks": list(self.unseen_subtasks),
        }

    # -- planning ----------------------------------------------------------------------------

    def plan(self, split: str, seed: int) -> EpisodePlan:
        """The episode of `seed` in `split`, drawn from its own stream (see tasks.registry)."""
        validate_split(split)
        validate_seed(seed)
        rng = random.Random(stream_seed(self.name, split, seed))
        cloth = draw_cloth(rng, self.cloth_kind, split)
        drafts = self.draw_steps(rng, split, cloth)
        if len(drafts) != self.num_steps:
            raise AssertionError(f"{self.name}: {len(drafts)} steps, protocol has {self.num_steps}")
        steps = tuple(
            StepPlan(
                index=i,
                instruction=d.instruction,
                pick_keypoint=d.pick,
                place_keypoint=d.place,
                gamma=self.gammas[i],
                lift_height_m=self.lift_height_m,
                speed_scale=self.speed_scale,
                method_acts=method_acts(split, d.unseen),
                subtask=d.subtask,
                seen_template=d.seen_template,
                primitive=self.primitives[i],
                unseen_subtask=d.unseen,
            )
            for i, d in enumerate(drafts)
        )
        tested = dict.fromkeys(s.subtask for s in steps if s.method_acts)
        return EpisodePlan(
            task=self.name,
            split=split,
            seed=seed,
            subtask="+".join(tested),
            cloth=cloth,
            steps=steps,
        )

    def draw_steps(self, rng: random.Random, split: str, cloth: ClothSetup) -> list[StepDraft]:
        raise NotImplementedError

    # -- helpers for subclasses --------------------------------------------------------------

    def word(self, rng: random.Random, label: str) -> str:
        """A direction word for an image-frame label ("top_left", "up", "left", ...)."""
        return choose(rng, self.protocol["position_templates"][label])

    def instruction(
        self, rng: random.Random, split: str, family: str, words: dict[str, str]
    ) -> tuple[str, bool]:
        """A filled instruction and whether its template is seen (usi: unseen templates)."""
        ts = self.templates[family]
        seen = split != "usi"
        return fill(choose(rng, ts.seen if seen else ts.unseen), words), seen

    def choices(self, split: str) -> list[Any]:
        """The sub-task choices an episode of `split` draws from (Triangle, Trousers).

        ut tests the held-out choices, si/usi the seen ones, and train draws from all of
        them, as Deng's demonstration generator does.
        """
        if split == "train":
            return [*self.protocol["seen_tasks"], *self.protocol["unseen_tasks"]]
        return list(self.protocol["unseen_tasks" if split == "ut" else "seen_tasks"])

    def _check_canonical_frame(self, cloth: ClothSetup) -> None:
        if quarter_turns(cloth.rotation_deg) != 0:
            raise AssertionError(f"{self.name}: rotation {cloth.rotation_deg} needs relabelling")


@register_task("corner")
class CornerFold(UnimanualTask):
    """Four corners to the centre in a random order; held out: bottom_right."""

    cloth_kind = "square"

    def draw_steps(self, rng: random.Random, split: str, cloth: ClothSetup) -> list[StepDraft]:
        kp = grid_keypoint_for(cloth.rotation_deg)
        unseen = set(self.protocol["unseen_tasks"])
        order = list(self.protocol["act_templates"])  # top_left, top_right, bottom_left, ...
        rng.shuffle(order)
        drafts = []
        for corner in order:
            words = {"which": self.word(rng, corner)}
            text, seen_t = self.instruction(rng, split, "", words)
            drafts.append(
                StepDraft(kp[corner], kp["center"], corner, corner in unseen, text, seen_t)
            )
        return drafts


@register_task("triangle")
class TriangleFold(UnimanualTask):
    """An ordered pair of corners, each to its diagonal opposite; held out: two pairs."""

    cloth_kind = "square"

    def draw_steps(self, rng: random.Random, split: str, cloth: ClothSetup) -> list[StepDraft]:
        kp = grid_keypoint_for(cloth.rotation_deg)
        pairs = self.choices(split)
        pair = pairs[rng.randrange(len(pairs))]
        held_out = pair in self.protocol["unseen_tasks"]
        opposite = self.protocol["corner_pairs"]
        drafts = []
        for corner in pair:
            target = opposite[corner]
            use_target_word = rng.random() >= 0.5  # Deng: family 1 if U(0,1) < 0.5
            words = {"which": self.word(rng, corner)}
            if use_target_word:
                words = {"which1": words["which"], "which2": self.word(rng, target)}
            family = "2" if use_target_word else "1"
            text, seen_t = self.instruction(rng, split, family, words)
            drafts.append(StepDraft(kp[corner], kp[target], corner, held_out, text, seen_t))
        return drafts


@register_task("half")
class HalfFold(UnimanualTask):
    """Deng's StraightFold on a rectangle: two corner steps then one midpoint step.

    The protocol's `act_templates[mode]` maps image-frame edges to keypoints for the angle
    mode of the rotation (tasks.frames.rectangle_mode). In every mode the canonical top edge
    (corners 0, 2) and bottom edge (6, 8) are the corner pairs and the canonical left/right
    midpoints (3, 5) the single points; only their image names change (mode 0: up/down are
    corner pairs and left/right midpoints; modes 1, 2: left/right are corner pairs and up/down
    midpoints). An episode is an (edge, edge) choice: a corner-pair edge E folded onto its
    opposite edge, corner by corner (pick act[E][i] -> place act[opp(E)][i], i = 0, 1, gamma
    0.9, "multi", template family 1 "from {which1} to {which2}" with E and opp(E)), then a
    midpoint edge F onto its opposite (pick act[F] -> place act[opp(F)], gamma 1.0,
    "single", family 2 "starting from the {which} side").

    Held out: "down". A step is held out when its edge is: in mode 0 the held-out choices
    fold the bottom corners up (the two corner steps are under test in ut, the midpoint step
    is the oracle's); in modes 1, 2 they fold the lower midpoint up (only the last step is
    under test). si/usi draw combinations without "down", ut combinations with it.
    """

    cloth_kind = "rectangle"

    def draw_steps(self, rng: random.Random, split: str, cloth: ClothSetup) -> list[StepDraft]:
        act = self.protocol["act_templates"][rectangle_mode(cloth.rotation_deg)]
        opposite = self.protocol["edge_pairs"]
        unseen = set(self.protocol["unseen_tasks"])
        pair_edges = [e for e in EDGE_LABELS if isinstance(act[e], list)]
        point_edges = [e for e in EDGE_LABELS if isinstance(act[e], int)]
        combos = [
            (e, f)
            for e in pair_edges
            for f in point_edges
            if split == "train" or bool({e, f} & unseen) == (split == "ut")
        ]
        edge, point_edge = combos[rng.randrange(len(combos))]
        drafts = []
        for i in range(2):
            target = opposite[edge]
            words = {"which1": self.word(rng, edge), "which2": self.word(rng, target)}
            text, seen_t = self.instruction(rng, split, "1", words)
            drafts.append(
                StepDraft(act[edge][i], act[target][i], edge, edge in unseen, text, seen_t)
            )
        target = opposite[point_edge]
        text, seen_t = self.instruction(rng, split, "2", {"which": self.word(rng, point_edge)})
        drafts.append(
            StepDraft(
                act[point_edge], act[target], point_edge, point_edge in unseen, text, seen_t
            )
        )
        return drafts


@register_task("tshirt")
class TshirtFold(UnimanualTask):
    """Sleeves in random order, then the hem to the shoulders; held out: the left sleeve."""

    cloth_kind = "tshirt"

    @staticmethod
    def _subtask_name(t: str | list[str]) -> str:
        return f"{t}_sleeve"  # the protocol's "left" / "right" name sleeves

    def draw_steps(self, rng: random.Random, split: str, cloth: ClothSetup) -> list[StepDraft]:
        self._check_canonical_frame(cloth)
        unseen = set(self.protocol["unseen_tasks"])
        sleeves = self.protocol["single_templates"]
        order = sorted(sleeves)  # left, right
        rng.shuffle(order)
        drafts = []
        for side in order:
            pick, place = sleeves[side]
            text, seen_t = self.instruction(rng, split, "1", {"which": self.word(rng, side)})
            drafts.append(StepDraft(pick, place, f"{side}_sleeve", side in unseen, text, seen_t))
        picks, places = self.protocol["multi_templates"]["upwards"]
        for pick, place in zip(picks, places, strict=True):
            text, seen_t = self.instruction(rng, split, "2", {})
            drafts.append(StepDraft(pick, place, "hem", False, text, seen_t))
        return drafts


@register_task("trousers")
class TrousersFold(UnimanualTask):
    """One leg over the other, then waist to hem; held out: the "right" fold direction."""

    cloth_kind = "trousers"

    def draw_steps(self, rng: random.Random, split: str, cloth: ClothSetup) -> list[StepDraft]:
        self._check_canonical_frame(cloth)
        choices = self.choices(split)
        side = choices[rng.randrange(len(choices))]
        held_out = side in self.protocol["unseen_tasks"]
        other = self.protocol["position_pairs"][side]
        picks, places = self.protocol["dual_templates"][side]
        drafts = []
        for pick, place in zip(picks, places, strict=True):
            words = {"which1": self.word(rng, side), "which2": self.word(rng, other)}
            text, seen_t = self.instruction(rng, split, "1", words)
            drafts.append(StepDraft(pick, place, side, held_out, text, seen_t))
        pick, place = self.protocol["single_templates"][side]
        text, seen_t = self.instruction(rng, split, "2", {})
        drafts.append(StepDraft(pick, place, "waist_to_hem", False, text, seen_t))
        return drafts
