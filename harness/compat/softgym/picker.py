"""SoftGym's `PickerPickPlace` action space on the harness's pick-and-place primitive.

An action is, per picker, `[x, y, z, pick]`: an absolute target in FleX's frame, and
whether the picker holds (pick > 0.5); with `relative` (SoftGym's action_mode "picker"),
`[dx, dy, dz, pick]`, a move from where the picker is. As in SoftGym, a picker first
picks or drops, then moves to its target (clipped into the picker bounds, less the picker radius).

The harness simulates a pick-and-place as one primitive (harness/sim/protocol.py), not
picker motion sub-step by sub-step, so a hold is replayed when it ends: the picker's
position when it picked is the pick point, its position when it dropped the place point,
and the highest point it reached in between the lift height; both pickers dropping in
the same action move together. Between the pick and the drop the cloth does not move yet
(docs/softgym.md: what is not supported).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness.compat.softgym.conversions import PARTICLE_RADIUS
from harness.compat.softgym.scene import Scene
from harness.sim.protocol import PickPlaceParams

#: The largest move per coordinate of a relative ("picker") action (SoftGym's Picker).
RELATIVE_MOVE = 0.01
MIN_LIFT = 0.01  # metres: a drag along the ground still lifts the held particle a little


@dataclass(frozen=True)
class Box:
    """A gym-style box space (what `action_space` and `observation_space` are in SoftGym),
    without gym. `sample()` draws from the space's own generator, as gym's does."""

    low: np.ndarray
    high: np.ndarray
    _rng: np.random.Generator = field(default_factory=np.random.default_rng, compare=False,
                                      repr=False)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.low.shape)

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Reseed `sample()`'s generator (gym's `Space.seed`)."""
        object.__setattr__(self, "_rng", np.random.default_rng(seed))
        return [seed]

    def sample(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """A uniform draw, from `rng` if given, else from the space's own generator."""
        if not (np.isfinite(self.low).all() and np.isfinite(self.high).all()):
            raise ValueError("sample() needs a bounded box; this one has infinite bounds")
        return (rng or self._rng).uniform(self.low, self.high).astype(np.float32)

    def contains(self, x: np.ndarray) -> bool:
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))


@dataclass
class _Hold:
    pick: np.ndarray
    peak: float


@dataclass
class PickerPickPlace:
    """Pickers with SoftGym's bounds and action layout (`num_picker` x [x, y, z, pick])."""

    num_picker: int = 2
    picker_radius: float = 0.05
    picker_threshold: float = 0.005
    particle_radius: float = PARTICLE_RADIUS
    picker_low: tuple[float, float, float] = (-0.5, 0.0, -0.5)
    picker_high: tuple[float, float, float] = (0.5, 0.3, 0.5)
    # SoftGym's action_mode "picker" (their Picker): [dx, dy, dz, pick] moves per picker
    relative: bool = False
    positions: np.ndarray = field(init=False)
    _holds: list[_Hold | None] = field(init=False)

    def __post_init__(self) -> None:
        if self.num_picker not in (1, 2):
            raise ValueError(f"num_picker {self.num_picker!r} is not supported; valid: 1, 2")
        self.low = np.array(self.picker_low, dtype=np.float64)
        self.high = np.array(self.picker_high, dtype=np.float64)
        self.positions = np.zeros((self.num_picker, 3))
        self._holds = [None] * self.num_picker

    @property
    def action_space(self) -> Box:
        if self.relative:  # Picker's: moves of at most 1 cm, pick in [0, 1]
            low = np.tile([-RELATIVE_MOVE] * 3 + [0.0], self.num_picker).astype(np.float32)
            high = np.tile([RELATIVE_MOVE] * 3 + [1.0], self.num_picker).astype(np.float32)
            return Box(low, high)
        low = np.tile(np.append(self.low, 0.0), self.num_picker).astype(np.float32)
        high = np.tile(np.append(self.high, 1.0), self.num_picker).astype(np.float32)
        return Box(low, high)

    def reset(self, center: np.ndarray) -> None:
        """Centre the bounds (x, z) on `center` and place the pickers around it, holding
        nothing (SoftGym's Picker.reset)."""
        c = np.asarray(center, dtype=np.float64)
        for i in (0, 2):
            offset = c[i] - (self.low[i] + self.high[i]) / 2.0
            self.low[i] += offset
            self.high[i] += offset
        r = np.sqrt(self.num_picker - 1) * self.picker_radius * 2.0
        a = 2 * np.pi * np.arange(self.num_picker) / self.num_picker
        self.positions = np.stack([c[0] + np.sin(a) * r, np.full_like(a, c[1]),
                                   c[2] + np.cos(a) * r], axis=1)
        self._holds = [None] * self.num_picker

    def clip(self, target: np.ndarray) -> np.ndarray:
        return np.clip(target, self.low + self.picker_radius, self.high - self.picker_radius)

    def step(self, action: np.ndarray, scene: Scene, speed: float | None = None) -> int:
        """Apply one action; returns how many pick-and-places the drops in it ran (0 or 1)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1, 4)
        if a.shape[0] != self.num_picker:
            raise ValueError(f"action has {a.size} values; valid: {4 * self.num_picker} "
                             f"([x, y, z, pick] for each of {self.num_picker} pickers)")
        holding = a[:, 3] > 0.5
        drops = []
        for i in range(self.num_picker):
            hold = self._holds[i]
            if holding[i] and hold is None:
                self._holds[i] = _Hold(self.positions[i].copy(), float(self.positions[i, 1]))
            elif not holding[i] and hold is not None:
                drops.append((hold, self.positions[i].copy()))
                self._holds[i] = None
        ran = 0
        if drops:
            self._run(drops, scene, speed)
            ran = 1
        targets = a[:, :3] + self.positions if self.relative else a[:, :3]
        self.positions = np.stack([self.clip(t) for t in targets])
        for i, hold in enumerate(self._holds):
            if hold is not None:
                hold.peak = max(hold.peak, float(self.positions[i, 1]))
        return ran

    def _run(self, drops: list[tuple[_Hold, np.ndarray]], scene: Scene,
             speed: float | None) -> None:
        moves, lift = [], MIN_LIFT
        for hold, place in drops:
            target = place.copy()
            target[1] = max(0.0, place[1] - self.picker_radius)  # the sphere's bottom
            moves.append((hold.pick, target))
            lift = max(lift, hold.peak - float(hold.pick[1]))
        scene.pick_and_place(moves, PickPlaceParams(lift_height=lift, speed=speed))
