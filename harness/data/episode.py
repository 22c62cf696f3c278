"""One demonstration episode as plain arrays: every step of the oracle's rollout.

`DemoStep` / `DemoEpisode` are the exchange type between whoever generates demonstrations
(the oracle's rollouts, `harness.demos`) and whoever consumes them (trainers, the
observation builder `harness.protocol.demo_observations`), so they check their arrays on
construction: a wrong dtype or shape is reported where it was made, not when a trainer
trips over it hours later.

An episode keeps every step of its plan, training or not: at evaluation a step's context
holds every previous keyframe, oracle steps included, and its subgoals are the frames after
each step, so a dataset that dropped the non-training steps could not rebuild what a model
is given (docs/protocol.md). The final frame (after the last step) is the last subgoal.

Actions are stored per arm, in `ARMS` order ("left", "right"), with an explicit `arm_active`
flag; an idle arm's row is zeros and inactive, never a magic -1 (docs/architecture.md,
"Conventions").
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

ARMS = ("left", "right")  # the order of the per-arm rows (harness.types.ARMS)

# Stored per-step arrays: name -> (dtype, per-step shape with symbolic H, W, N).
STEP_ARRAYS: dict[str, tuple[np.dtype, tuple[str | int, ...]]] = {
    "rgb": (np.dtype(np.uint8), ("H", "W", 3)),
    "depth": (np.dtype(np.float32), ("H", "W")),
    "mask": (np.dtype(np.bool_), ("H", "W")),
    "arm_active": (np.dtype(np.bool_), (2,)),
    "arm_pick_px": (np.dtype(np.float32), (2, 2)),
    "arm_place_px": (np.dtype(np.float32), (2, 2)),
    "arm_pick_world": (np.dtype(np.float64), (2, 3)),
    "arm_place_world": (np.dtype(np.float64), (2, 3)),
    "positions_before": (np.dtype(np.float64), ("N", 3)),
    "positions_after": (np.dtype(np.float64), ("N", 3)),
}

# Stored once per episode: the frame after the last step.
FINAL_ARRAYS: dict[str, tuple[np.dtype, tuple[str | int, ...]]] = {
    "final_rgb": (np.dtype(np.uint8), ("H", "W", 3)),
    "final_depth": (np.dtype(np.float32), ("H", "W")),
    "final_mask": (np.dtype(np.bool_), ("H", "W")),
}

_ARM_ROWS = ("arm_pick_px", "arm_place_px", "arm_pick_world", "arm_place_world")


def _coerce(name: str, value: object, dtype: np.dtype) -> np.ndarray:
    """`value` as the stored `dtype` of array `name`, refusing lossy conversions.

    Floats may narrow (float64 pixels -> float32); images must already be uint8 and masks
    bool, because casting a float image or an integer label image would silently change
    what was recorded.
    """
    arr = np.asarray(value)
    ok = {
        "u": arr.dtype == np.uint8,
        "b": arr.dtype == np.bool_,
        "f": arr.dtype.kind in "fiu" and arr.dtype != np.bool_,
    }[dtype.kind]
    if not ok:
        raise ValueError(f"{name} must be {dtype} (got {arr.dtype})")
    return arr.astype(dtype, copy=False)


def _check_arrays(owner: object, specs: Mapping[str, tuple[np.dtype, tuple[str | int, ...]]],
                  sizes: dict[str, int]) -> None:
    """Coerce and shape-check the attributes `specs` names on `owner` (a frozen dataclass);
    symbolic sizes (H, W, N) must agree with each other and with `sizes`."""
    for name, (dtype, shape) in specs.items():
        arr = _coerce(name, getattr(owner, name), dtype)
        if arr.ndim != len(shape):
            raise ValueError(f"{name} must have shape {_fmt(shape)} (got {arr.shape})")
        for dim, want in zip(arr.shape, shape, strict=True):
            if isinstance(want, int):
                if dim != want:
                    raise ValueError(f"{name} must have shape {_fmt(shape)} (got {arr.shape})")
            elif sizes.setdefault(want, dim) != dim:
                raise ValueError(f"{name} has {want} = {dim}, other arrays {sizes[want]}")
        object.__setattr__(owner, name, arr)


@dataclass(frozen=True)
class DemoStep:
    """One pick-and-place of a demonstration, with the frame the action was chosen from.

    Attributes:
        instruction: the language instruction of this step.
        subtask: the step's sub-task label (e.g. "left_sleeve").
        index: the step's index in the episode plan (`StepPlan.index`).
        training: a demonstration step (`StepPlan.method_acts` in the train split: a seen
            sub-task); False for the held-out steps the oracle performs for the sequence.
        rgb, depth, mask: the observation before the action: (H, W, 3) uint8, (H, W)
            float32 metres along the optical axis, (H, W) bool cloth pixels.
        arm_active: (2,) bool per arm ("left", "right"): which arms act in this step.
        arm_pick_px, arm_place_px: (2, 2) float32 pixel (u, v) per arm (zeros when idle).
        arm_pick_world, arm_place_world: (2, 3) float64 world points per arm (metres, z-up).
        positions_before, positions_after: (N, 3) float64 cloth vertex positions.
    """

    instruction: str
    subtask: str
    index: int
    training: bool
    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    arm_active: np.ndarray
    arm_pick_px: np.ndarray
    arm_place_px: np.ndarray
    arm_pick_world: np.ndarray
    arm_place_world: np.ndarray
    positions_before: np.ndarray
    positions_after: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.instruction, str) or not isinstance(self.subtask, str):
            raise ValueError("instruction and subtask must be strings")
        if isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer)) \
                or self.index < 0:
            raise ValueError(f"index must be a step index >= 0 (got {self.index!r})")
        if not isinstance(self.training, (bool, np.bool_)):
            raise ValueError(f"training must be a bool (got {self.training!r})")
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "training", bool(self.training))
        _check_arrays(self, STEP_ARRAYS, {})
        if not self.arm_active.any():
            raise ValueError("arm_active marks no arm; a demonstration step acts with at "
                             f"least one of {', '.join(ARMS)}")
        for name in _ARM_ROWS:
            if getattr(self, name)[~self.arm_active].any():
                raise ValueError(f"{name} of an idle arm must be zeros (arm_active marks it)")

    @classmethod
    def one_arm(cls, arm: str, pick_px: np.ndarray, place_px: np.ndarray,
                pick_world: np.ndarray, place_world: np.ndarray, **fields: object) -> DemoStep:
        """A step where only `arm` acts (unimanual tasks act with "right", as
        `harness.types.Action.single`); the other arm is marked idle."""
        if arm not in ARMS:
            raise ValueError(f"unknown arm {arm!r}; valid arms: {', '.join(ARMS)}")
        row = ARMS.index(arm)
        arrays = {}
        for name, value, dim in (("arm_pick_px", pick_px, 2), ("arm_place_px", place_px, 2),
                                 ("arm_pick_world", pick_world, 3),
                                 ("arm_place_world", place_world, 3)):
            full = np.zeros((2, dim), np.float64)
            full[row] = np.asarray(value, np.float64)
            arrays[name] = full
        active = np.zeros(2, bool)
        active[row] = True
        return cls(arm_active=active, **arrays, **fields)  # type: ignore[arg-type]

    @classmethod
    def from_arms(cls, moves: Mapping[str, tuple[object, object, object, object]],
                  **fields: object) -> DemoStep:
        """A step where the arms `moves` names act, each with (pick_px, place_px,
        pick_world, place_world); the arms it leaves out are idle. Bimanual tasks' steps
        (docs/bimanual.md) are made here, with one or both arms."""
        unknown = [a for a in moves if a not in ARMS]
        if unknown or not moves:
            raise ValueError(f"unknown or no arms {unknown or list(moves)}; valid arms: "
                             f"{', '.join(ARMS)}")
        arrays = {name: np.zeros((2, dim), np.float64)
                  for name, dim in zip(_ARM_ROWS, (2, 2, 3, 3), strict=True)}
        active = np.zeros(2, bool)
        for arm, values in moves.items():
            row = ARMS.index(arm)
            active[row] = True
            for name, value in zip(_ARM_ROWS, values, strict=True):
                arrays[name][row] = np.asarray(value, np.float64)
        return cls(arm_active=active, **arrays, **fields)  # type: ignore[arg-type]

    @property
    def arms(self) -> tuple[str, ...]:
        """Names of the acting arms, in `ARMS` order."""
        return tuple(a for a, on in zip(ARMS, self.arm_active, strict=True) if on)

    @property
    def arm(self) -> str:
        """The acting arm of a one-arm step (ValueError for a two-arm step)."""
        arms = self.arms
        if len(arms) != 1:
            raise ValueError(f"step {self.index} acts with {len(arms)} arms "
                             f"({', '.join(arms)}); read arm_pick_px / arm_place_px")
        return arms[0]

    def _acting(self, name: str) -> np.ndarray:
        return getattr(self, name)[ARMS.index(self.arm)]

    @property
    def pick_px(self) -> np.ndarray:
        """(2,) float32 pick pixel of the acting arm (one-arm steps)."""
        return self._acting("arm_pick_px")

    @property
    def place_px(self) -> np.ndarray:
        return self._acting("arm_place_px")

    @property
    def pick_world(self) -> np.ndarray:
        return self._acting("arm_pick_world")

    @property
    def place_world(self) -> np.ndarray:
        return self._acting("arm_place_world")

    @property
    def image_shape(self) -> tuple[int, int]:
        return int(self.depth.shape[0]), int(self.depth.shape[1])

    @property
    def num_vertices(self) -> int:
        return int(self.positions_before.shape[0])


@dataclass(frozen=True)
class DemoEpisode:
    """A whole demonstration: what was asked (task, sub-task, split, seed), on which cloth
    and camera (JSON-like dicts, e.g. `ClothSetup` as a dict and `Camera.to_dict()`), every
    step of the plan in order (indices 0..S-1; image size and vertex count fixed per
    episode) and the frame after the last step (`final_rgb`, `final_depth`, `final_mask`)."""

    task: str
    subtask: str
    split: str
    seed: int
    cloth: Mapping = field(default_factory=dict)
    camera: Mapping = field(default_factory=dict)
    steps: tuple[DemoStep, ...] = ()
    final_rgb: np.ndarray | None = None
    final_depth: np.ndarray | None = None
    final_mask: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "steps", tuple(self.steps))
        if not self.steps:
            raise ValueError("a demo episode needs at least one step")
        first = self.steps[0]
        for i, step in enumerate(self.steps):
            if not isinstance(step, DemoStep):
                raise ValueError(f"step {i} is a {type(step).__name__}, not a DemoStep")
            if step.index != i:
                raise ValueError(f"step {i} has index {step.index}; an episode holds every "
                                 "step of its plan in order (indices 0..S-1)")
            if step.image_shape != first.image_shape:
                raise ValueError(f"step {i} image is {step.image_shape}, "
                                 f"step 0 {first.image_shape}")
            if step.num_vertices != first.num_vertices:
                raise ValueError(f"step {i} has {step.num_vertices} vertices, "
                                 f"step 0 {first.num_vertices}")
        if any(getattr(self, name) is None for name in FINAL_ARRAYS):
            raise ValueError("a demo episode needs its final frame (final_rgb, final_depth, "
                             "final_mask: the frame after the last step)")
        h, w = first.image_shape
        _check_arrays(self, FINAL_ARRAYS, {"H": h, "W": w})

    @property
    def num_steps(self) -> int:
        return len(self.steps)

    @property
    def instructions(self) -> list[str]:
        return [s.instruction for s in self.steps]

    @property
    def step_subtasks(self) -> list[str]:
        return [s.subtask for s in self.steps]

    @property
    def training_steps(self) -> tuple[int, ...]:
        """Indices of the demonstration steps (what a learner is trained to perform)."""
        return tuple(s.index for s in self.steps if s.training)

    def depth_after(self) -> np.ndarray:
        """(S, H, W) float32: the depth after each step (the next step's frame, then the
        final frame): the subgoal frames evaluation gives goal-conditioned methods."""
        frames = [s.depth for s in self.steps[1:]] + [self.final_depth]
        return np.stack(frames).astype(np.float32, copy=False)

    def stacked(self, name: str) -> np.ndarray:
        """Array `name` of every step stacked along a leading step axis: (S, ...)."""
        if name not in STEP_ARRAYS:
            raise KeyError(f"unknown step array {name!r}; valid: {', '.join(STEP_ARRAYS)}")
        return np.stack([getattr(s, name) for s in self.steps])


def _fmt(shape: tuple[str | int, ...]) -> str:
    return "(" + ", ".join(str(d) for d in shape) + ")"
