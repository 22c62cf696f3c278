"""Gripper paths: a half-ellipse arc from pick to place, sampled at uniform arc length.

Why an arc: lifting straight up, moving across at height and lowering drags the unmoved
part of the cloth; a half-ellipse over the fold line lays the grasped part down the way a
person folds (NOTES.md §6: markedly better folds in every simulator tried).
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

    @property
    def length(self) -> float:
        return float(self.cumulative[-1])

    def at(self, s: float) -> np.ndarray:
        if self.length <= 0.0:
            return self.points[-1].copy()
        target = float(np.clip(s, 0.0, 1.0)) * self.length
        return np.array([np.interp(target, self.cumulative, self.points[:, k]) for k in range(3)])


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
    return Path(points=points, cumulative=np.concatenate([[0.0], np.cumsum(seg)]))
