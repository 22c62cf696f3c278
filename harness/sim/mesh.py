"""Cloth meshes as plain arrays: what every physics backend and the oracle share.

A mesh is canonical (flat, centred at the origin, z = 0, garment "up" along +y) until
`placed` rotates and shifts it into an episode's initial configuration. Keypoints are
vertex indices, so the oracle can re-read their positions after every action whatever the
cloth has done.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class ClothMesh:
    """A triangle mesh with named keypoints and canonical (NOCS) coordinates.

    Attributes:
        kind: garment family ("square", "rectangle", "tshirt", "trousers", "skirt", "top").
        vertices: (N, 3) float64 positions in metres, world z-up.
        faces: (F, 3) int64 vertex indices, counter-clockwise seen from +z.
        keypoints: (K,) int64 vertex index of each keypoint; keypoint id = position here.
        keypoint_names: K names, e.g. "top_left" or "left_sleeve_tip".
        nocs: (N, 3) float64 canonical coordinates in [0, 1]^3 (x right, y up, z = 0.5 flat).
        uvs: (N, 2) float64 texture coordinates in [0, 1]^2.
    """

    kind: str
    vertices: np.ndarray
    faces: np.ndarray
    keypoints: np.ndarray
    keypoint_names: tuple[str, ...]
    nocs: np.ndarray
    uvs: np.ndarray
    metadata: dict = field(default_factory=dict)

    @property
    def num_vertices(self) -> int:
        return int(self.vertices.shape[0])

    def keypoint_positions(self, positions: np.ndarray | None = None) -> np.ndarray:
        """(K, 3) keypoint positions, read from `positions` (current state) or the mesh."""
        source = self.vertices if positions is None else positions
        return np.asarray(source)[self.keypoints]

    def edges(self) -> np.ndarray:
        """(E, 2) unique undirected edges, sorted, for stretch checks and springs."""
        f = self.faces
        pairs = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=0)
        pairs = np.sort(pairs, axis=1)
        return np.unique(pairs, axis=0)

    def area(self) -> float:
        """Total area in square metres of the mesh as given (flat: the cloth's area)."""
        v = self.vertices
        a, b, c = v[self.faces[:, 0]], v[self.faces[:, 1]], v[self.faces[:, 2]]
        return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())

    def with_vertices(self, vertices: np.ndarray) -> ClothMesh:
        return replace(self, vertices=np.asarray(vertices, dtype=np.float64))

    def write_obj(self, path: str | Path) -> Path:
        """Write a Wavefront OBJ with texture coordinates (vertex order is preserved:
        PyBullet's simulation mesh keeps OBJ vertex order, which our indices rely on)."""
        path = Path(path)
        lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in self.vertices]
        lines += [f"vt {u:.9f} {v:.9f}" for u, v in self.uvs]
        lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in (self.faces + 1)]
        path.write_text("\n".join(lines) + "\n")
        return path


def placed(mesh: ClothMesh, rotation_deg: float, shift_xy: tuple[float, float],
           height: float = 0.0) -> ClothMesh:
    """The mesh rotated about the vertical axis through its centre, then shifted."""
    theta = np.deg2rad(rotation_deg)
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    centre = mesh.vertices.mean(axis=0)
    v = (mesh.vertices - centre) @ rot.T + centre
    v = v + np.array([shift_xy[0], shift_xy[1], height])
    return mesh.with_vertices(v)
