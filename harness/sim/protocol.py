"""The backend-neutral cloth simulator interface (PyBullet is the default backend).

Everything above `harness.sim` talks to cloth only through `ClothSim`, so a second
physics backend is a new module implementing this protocol, never an `if` in the first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from harness.camera import Camera
from harness.sim.mesh import ClothMesh


@dataclass(frozen=True)
class GripperMove:
    """One gripper's pick and place targets, world metres (z-up)."""

    pick: tuple[float, float, float]
    place: tuple[float, float, float]


@dataclass(frozen=True)
class PickPlaceParams:
    """Per-call primitive parameters (tasks differ in lift height and speed)."""

    lift_height: float = 0.1  # metres above the pick height at the top of the path
    speed: float | None = None  # metres per second along the path; None: SimConfig.gripper_speed
    grasp_radius: float | None = None  # "arc" style only; None: the config default
    require_grasp: bool = False  # raise EmptyGraspError instead of reporting an empty grasp


@dataclass(frozen=True)
class PickPlaceReport:
    """What a pick-and-place did: which vertices each gripper held, and how long it ran."""

    grasped_vertices: tuple[np.ndarray, ...]
    move_steps: int
    settle_steps: int
    settled: bool  # False when settling stopped at its cap before the cloth was still
    slipped: bool = False  # the cloth slipped out of the hand before the place point
    repaired_steps: int = 0  # physics steps undone as contact glitches (pybullet_backend.py)

    @property
    def empty_grasp(self) -> bool:
        return any(len(g) == 0 for g in self.grasped_vertices)


@dataclass(frozen=True)
class RenderedFrame:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32, metres along the optical axis
    mask: np.ndarray  # (H, W) bool, cloth pixels


@dataclass
class SimState:
    """An opaque, restorable snapshot; `positions` is always present for inspection."""

    positions: np.ndarray
    extra: dict = field(default_factory=dict)


@runtime_checkable
class ClothSim(Protocol):
    def load_cloth(self, mesh: ClothMesh, appearance_seed: int = 0) -> None:
        """Create the cloth from `mesh` (vertex order kept) with a seeded appearance."""

    def settle(self, max_seconds: float | None = None) -> int:
        """Step until the cloth is still (or the cap); returns the steps taken."""

    def positions(self) -> np.ndarray:
        """(N, 3) float64 vertex positions in mesh vertex order, metres, z-up."""

    def save_state(self) -> SimState: ...

    def restore_state(self, state: SimState) -> None: ...

    def pick_and_place(self, moves: list[GripperMove],
                       params: PickPlaceParams) -> PickPlaceReport:
        """Quasi-static pick-and-place with one or two grippers acting at once."""

    def render(self, camera: Camera) -> RenderedFrame: ...

    def close(self) -> None: ...
