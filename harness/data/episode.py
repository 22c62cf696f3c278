"""One demonstration episode as plain arrays: what the oracle recorded, step by step.

`DemoStep` / `DemoEpisode` are the exchange type between whoever generates demonstrations
(the evaluator rolling out the oracle) and whoever consumes them (trainers), so they check
their arrays on construction: a wrong dtype or shape is reported where it was made, not
when a trainer trips over it hours later.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

# Stored per-step arrays: name -> (dtype, per-step shape with symbolic H, W, N).
STEP_ARRAYS: dict[str, tuple[np.dtype, tuple[str | int, ...]]] = {
    "rgb": (np.dtype(np.uint8), ("H", "W", 3)),
    "depth": (np.dtype(np.float32), ("H", "W")),
    "mask": (np.dtype(np.bool_), ("H", "W")),
    "pick_px": (np.dtype(np.float32), (2,)),
    "place_px": (np.dtype(np.float32), (2,)),
    "pick_world": (np.dtype(np.float64), (3,)),
    "place_world": (np.dtype(np.float64), (3,)),
    "positions_before": (np.dtype(np.float64), ("N", 3)),
    "positions_after": (np.dtype(np.float64), ("N", 3)),
}


def _coerce(name: str, value: object) -> np.ndarray:
    """`value` as the stored dtype of array `name`, refusing lossy conversions.

    Floats may narrow (float64 pixels -> float32); images must already be uint8 and masks
    bool, because casting a float image or an integer label image would silently change
    what was recorded.
    """
    dtype, _ = STEP_ARRAYS[name]
    arr = np.asarray(value)
    ok = {
        "u": arr.dtype == np.uint8,
        "b": arr.dtype == np.bool_,
        "f": arr.dtype.kind in "fiu" and arr.dtype != np.bool_,
    }[dtype.kind]
    if not ok:
        raise ValueError(f"{name} must be {dtype} (got {arr.dtype})")
    return arr.astype(dtype, copy=False)


@dataclass(frozen=True)
class DemoStep:
    """One pick-and-place of a demonstration, with the frame the action was chosen from.

    Attributes:
        instruction: the language instruction of this step.
        subtask: the step's sub-task label (e.g. "left_sleeve").
        rgb, depth, mask: the observation before the action: (H, W, 3) uint8, (H, W)
            float32 metres along the optical axis, (H, W) bool cloth pixels.
        pick_px, place_px: (2,) float32 pixel (u, v) of the action.
        pick_world, place_world: (3,) float64 world points (metres, z-up).
        positions_before, positions_after: (N, 3) float64 cloth vertex positions.
    """

    instruction: str
    subtask: str
    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    pick_px: np.ndarray
    place_px: np.ndarray
    pick_world: np.ndarray
    place_world: np.ndarray
    positions_before: np.ndarray
    positions_after: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.instruction, str) or not isinstance(self.subtask, str):
            raise ValueError("instruction and subtask must be strings")
        sizes: dict[str, int] = {}
        for name, (_, shape) in STEP_ARRAYS.items():
            arr = _coerce(name, getattr(self, name))
            if arr.ndim != len(shape):
                raise ValueError(f"{name} must have shape {_fmt(shape)} (got {arr.shape})")
            for dim, want in zip(arr.shape, shape, strict=True):
                if isinstance(want, int):
                    if dim != want:
                        raise ValueError(f"{name} must have shape {_fmt(shape)} (got {arr.shape})")
                elif sizes.setdefault(want, dim) != dim:
                    raise ValueError(f"{name} has {want} = {dim}, other arrays {sizes[want]}")
            object.__setattr__(self, name, arr)

    @property
    def image_shape(self) -> tuple[int, int]:
        return int(self.depth.shape[0]), int(self.depth.shape[1])

    @property
    def num_vertices(self) -> int:
        return int(self.positions_before.shape[0])


@dataclass(frozen=True)
class DemoEpisode:
    """A whole demonstration: what was asked (task, sub-task, split, seed), on which cloth
    and camera (JSON-like dicts, e.g. `ClothSetup` as a dict and `Camera.to_dict()`),
    and the recorded steps (at least one; image size and vertex count fixed per episode)."""

    task: str
    subtask: str
    split: str
    seed: int
    cloth: Mapping = field(default_factory=dict)
    camera: Mapping = field(default_factory=dict)
    steps: tuple[DemoStep, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "steps", tuple(self.steps))
        if not self.steps:
            raise ValueError("a demo episode needs at least one step")
        first = self.steps[0]
        for i, step in enumerate(self.steps):
            if not isinstance(step, DemoStep):
                raise ValueError(f"step {i} is a {type(step).__name__}, not a DemoStep")
            if step.image_shape != first.image_shape:
                raise ValueError(f"step {i} image is {step.image_shape}, "
                                 f"step 0 {first.image_shape}")
            if step.num_vertices != first.num_vertices:
                raise ValueError(f"step {i} has {step.num_vertices} vertices, "
                                 f"step 0 {first.num_vertices}")

    @property
    def num_steps(self) -> int:
        return len(self.steps)

    @property
    def instructions(self) -> list[str]:
        return [s.instruction for s in self.steps]

    @property
    def step_subtasks(self) -> list[str]:
        return [s.subtask for s in self.steps]

    def stacked(self, name: str) -> np.ndarray:
        """Array `name` of every step stacked along a leading step axis: (S, ...)."""
        if name not in STEP_ARRAYS:
            raise KeyError(f"unknown step array {name!r}; valid: {', '.join(STEP_ARRAYS)}")
        return np.stack([getattr(s, name) for s in self.steps])


def _fmt(shape: tuple[str | int, ...]) -> str:
    return "(" + ", ".join(str(d) for d in shape) + ")"
