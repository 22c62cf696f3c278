"""Episode plans: what a task asks for in one episode, as pure data (no physics, no torch).

A task turns (split, seed) into an `EpisodePlan`. The harness builds the cloth from
`cloth`, then per step lets the method (or the oracle, where `method_acts` is False) act.
Keypoint ids index the mesh's keypoint list (3x3 grid `row*3+col` for square/rectangle,
0 = top-left of the canonical, unrotated cloth; 8 garment keypoints otherwise); direction
words in `instruction` are already resolved in the image frame for this episode's rotation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class ClothSetup:
    """The initial configuration of the cloth, drawn from the episode seed."""

    kind: str  # "square" | "rectangle" | "tshirt" | "trousers" (bimanual: "skirt", "top")
    width_m: float  # canonical extent along x (before rotation)
    height_m: float  # canonical extent along y
    rotation_deg: float  # about the vertical axis, counter-clockwise seen from above
    shift_m: tuple[float, float]  # planar shift of the centre
    appearance_seed: int  # colours / pattern of the cloth


@dataclass(frozen=True)
class StepPlan:
    """One single-arm pick-and-place of the oracle's sequence.

    Oracle rule (Deng et al.): pick = keypoint[pick_keypoint];
    place = pick + gamma * (keypoint[place_keypoint] - pick), keypoints re-read now.
    """

    index: int
    instruction: str
    pick_keypoint: int
    place_keypoint: int
    gamma: float
    lift_height_m: float
    speed_scale: float  # relative to the simulator's default speed (protocol speed / 0.005)
    # False: the oracle performs this step (not under test in this split). In `train` the
    # oracle performs every step and True marks the steps kept as demonstrations.
    method_acts: bool
    subtask: str  # e.g. "top_left", "left", "right_sleeve"
    seen_template: bool  # the instruction's template is a seen one
    primitive: str = "single"  # the protocol's label ("single" / "multi"); both are one pick
    # The step belongs to a held-out sub-task (Deng's `unseen_flags`): never a training
    # demonstration; performed by the oracle in si/usi and by the method in ut.
    unseen_subtask: bool = False


@dataclass(frozen=True)
class ArmPlan:
    """What one arm of a bimanual step does, by Deng's oracle rule (as `StepPlan`):
    pick = keypoint[pick_keypoint]; place = pick + gamma * (keypoint[place_keypoint] - pick)."""

    pick_keypoint: int
    place_keypoint: int
    gamma: float


@dataclass(frozen=True)
class BimanualStepPlan:
    """One pick-and-place of a bimanual task: each arm's move, `None` for an idle arm.

    A separate type rather than new `StepPlan` fields, so that the unimanual plans (and the
    cache keys made from `EpisodePlan.to_dict()`) keep their bytes. The fields shared with
    `StepPlan` mean the same; `unseen_subtask` marks a held-out semantic location pair
    (tasks/bimanual/suite.py). `pick_location` / `place_location` are the common
    locations Algorithm 1 gave the annotation (`place_location` is "" for a sleeve step,
    whose place the paper does not label); `template_kind` is its table ("sleeves",
    "refine" or "fold").
    """

    index: int
    instruction: str
    left: ArmPlan | None
    right: ArmPlan | None
    lift_height_m: float
    speed_scale: float
    method_acts: bool
    subtask: str  # "<pick location> -> <place location>" (sleeves: "<side> sleeve")
    seen_template: bool
    primitive: str  # "bimanual" (both arms) or "one_arm"
    unseen_subtask: bool
    pick_location: str
    place_location: str
    template_kind: str

    def __post_init__(self) -> None:
        if self.left is None and self.right is None:
            raise ValueError(f"bimanual step {self.index} moves no arm")

    @property
    def arms(self) -> dict[str, ArmPlan]:
        """The acting arms' moves, in the order ("left", "right") of `harness.types.ARMS`."""
        return {name: arm for name, arm in (("left", self.left), ("right", self.right))
                if arm is not None}

    @property
    def max_arms(self) -> int:
        """How many arms a method may move on this step (a unimanual step allows one)."""
        return 2


@dataclass(frozen=True)
class EpisodePlan:
    task: str
    split: str  # "train" | "si" | "usi" | "ut"
    seed: int
    subtask: str  # sub-tasks of the method's steps, "+"-joined in step order (ut: held-out)
    cloth: ClothSetup
    steps: tuple[StepPlan | BimanualStepPlan, ...]

    def to_dict(self) -> dict:
        return asdict(self)

    def method_steps(self) -> tuple[StepPlan | BimanualStepPlan, ...]:
        """The steps the method performs (in `train`: the steps kept as demonstrations)."""
        return tuple(s for s in self.steps if s.method_acts)
