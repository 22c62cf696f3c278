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

    kind: str  # "square" | "rectangle" | "tshirt" | "trousers"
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
class EpisodePlan:
    task: str
    split: str  # "train" | "si" | "usi" | "ut"
    seed: int
    subtask: str  # sub-tasks of the method's steps, "+"-joined in step order (ut: held-out)
    cloth: ClothSetup
    steps: tuple[StepPlan, ...]

    def to_dict(self) -> dict:
        return asdict(self)

    def method_steps(self) -> tuple[StepPlan, ...]:
        """The steps the method performs (in `train`: the steps kept as demonstrations)."""
        return tuple(s for s in self.steps if s.method_acts)
