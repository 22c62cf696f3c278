"""Gripper paths from pick to place, parametrised by arc length.

Two shapes, one per `SimConfig.pick_place_style`:
- `lift_move_lower_path` ("deng"): Deng et al.'s picker goes straight up, across at the
  lift height and straight down. With a single grasped vertex it folds best of the two on
  the protocol's oracle steps (benchmarks/pick_place_style.py).
- `half_ellipse_path` ("arc"): with a multi-vertex grasp, lifting straight up, moving
  across at height and lowering drags the unmoved part of the cloth; a half-ellipse over
  the fold line lays the grasped part down the way a person folds.

In the arc style the grasped patch turns over with the fold (by the angle of the hand seen
from the chord's midpoint, about the horizontal axis across the chord): a pinched corner
pivots in the hand, and holding a multi-vertex patch rigidly level lands its vertices
unmirrored, a spacing or two off their fold targets (measured: corner-to-centre 2.5 cm -> 0.07 cm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_SAMPLES = 512


@dataclass(frozen=True)
class Path:
    """A polyline with cumulative arc length; `at(s)` for s in [0, 1] by arc length."""

    points: np.ndarray  # (M, 3)
    cumulative: np.ndarray  # (M,)
    flip_axis: np.ndarray  # (3,) unit horizontal axis the grasped patch turns about
    angles: np.ndarray  # (M,) turn of the grasped patch at each point, 0 -> pi
    # (M - 1,) the segments that carry the grasp across high above the cloth (the middle
    # one of "deng"'s path), which may move faster (SimConfig.carry_speed_scale)
    carry: np.ndarray | None = None

    @property
    def length(self) -> float:
        return float(self.cumulative[-1])

    def _times(self, speed: float, carry_scale: float) -> np.ndarray:
        """(M,) the time at each point, moving at `speed`, carry segments `carry_scale`x."""
        seg = np.diff(self.cumulative)
        carry = np.zeros(len(seg), bool) if self.carry is None else self.carry
        return np.concatenate([[0.0], np.cumsum(seg / np.where(carry, speed * carry_scale,
                                                                  speed))])

    def duration(self, speed: float, carry_scale: float = 1.0) -> float:
        """Seconds from start to end at `speed`, the carry segments `carry_scale` x faster."""
        return float(self._times(speed, carry_scale)[-1])

    def fraction_at(self, f: float, speed: float, carry_scale: float) -> float:
        """The arc-length fraction reached after the time fraction `f` of the duration."""
        if self.length <= 0.0:
            return 1.0
        times = self._times(speed, carry_scale)
        return float(np.interp(float(np.clip(f, 0.0, 1.0)) * times[-1], times,
                               self.cumulative)) / self.length

    def at(self, s: float) -> np.ndarray:
        if self.length <= 0.0:
            return self.points[-1].copy()
        target = float(np.clip(s, 0.0, 1.0)) * self.length
        return np.array([np.interp(target, self.cumulative, self.points[:, k]) for k in range(3)])

    def angle_at(self, s: float) -> float:
        """How far the grasped patch has turned over (radians) at arc-length fraction s."""
        if self.length <= 0.0:
            return 0.0
        return float(np.interp(float(np.clip(s, 0.0, 1.0)) * self.length, self.cumulative,
                               self.angles))


def half_ellipse_path(start: np.ndarray, end: np.ndarray, lift_height: float) -> Path:
    """Half ellipse in the vertical plane through start and end, peaking `lift_height`
    above the straight segment between them (a pure lift when start == end in xy)."""
    start = np.asarray(start, dtype=np.float64)
    end = np.asarray(end, dtype=np.float64)
    theta = np.linspace(0.0, np.pi, _SAMPLES)
    blend = (1.0 - np.cos(theta)) / 2.0  # 0 -> 1 along the chord
    points = start + np.outer(blend, end - start)
    points[:, 2] += lift_height * np.sin(theta)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    chord = (end - start)[:2]
    if np.linalg.norm(chord) < 1e-9:  # a pure lift: nothing to turn over
        axis, angles = np.array([1.0, 0.0, 0.0]), np.zeros(_SAMPLES)
    else:
        d = np.array([chord[0], chord[1], 0.0]) / np.linalg.norm(chord)
        half_chord = float(np.linalg.norm(chord)) / 2.0
        # the direction from the chord's midpoint (about where the fold line lies) to the hand
        angles = np.arctan2(lift_height * np.sin(theta), half_chord * np.cos(theta))
        axis = np.cross([0.0, 0.0, 1.0], d)
    return Path(points=points, cumulative=np.concatenate([[0.0], np.cumsum(seg)]),
                flip_axis=axis, angles=angles)


def lift_move_lower_path(start: np.ndarray, end: np.ndarray, lift_height: float) -> Path:
    """Straight up by `lift_height` above the higher of start and end, straight across,
    straight down to `end`: the picker path of Deng et al.'s pick-and-place. Nothing turns
    over (the grasp is a single vertex, which has no orientation to keep)."""
    start = np.asarray(start, dtype=np.float64)
    end = np.asarray(end, dtype=np.float64)
    top = max(float(start[2]), float(end[2])) + max(0.0, float(lift_height))
    points = np.array([start, [start[0], start[1], top], [end[0], end[1], top], end])
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return Path(points=points, cumulative=np.concatenate([[0.0], np.cumsum(seg)]),
                flip_axis=np.array([1.0, 0.0, 0.0]), angles=np.zeros(len(points)),
                carry=np.array([False, True, False]))
