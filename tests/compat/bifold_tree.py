"""A tiny BiFold bimanual dataset in the official layout, written from its description
(harness/compat/bifold/layout.py's docstring names the official files), for the importer
tests. Two sequences of a 5 x 5 vertex cloth, 48 px renders from an oblique camera:

    00001_Tshirt_000000    a two-arm step (train), a left-arm step (test partition), a
                           right-arm step (train); the last end frame is rendered
    00002_Trousers_000001  two two-arm steps (train); the second's official context also
                           lists a frame no row starts at (an action the official filter
                           dropped), and its end frame is not rendered

The expected pixels are worked out here in OpenCV's camera convention, independently of
the official projection the importer follows (Blender's camera, then a mirrored u).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zarr
from PIL import Image

ZARR_MAJOR = int(zarr.__version__.split(".")[0])
SIZE = 48  # not the tiny preset's 64: the tower's resize is on the way
FOCAL = 0.5 * SIZE / math.tan(math.radians(17.0))
BACKGROUND = 65535  # the uint16 depth PNG's value off the cloth
COLUMNS = ["", "left_start_idx", "left_grip_from", "left_grip_to", "left_end_idx",
           "right_start_idx", "right_grip_from", "right_grip_to", "right_end_idx", "text",
           "bad_sequence", "info", "context"]


@dataclass
class Arm:
    start: str
    end: str
    grip_from: list[int]
    grip_to: list[int]


@dataclass
class Row:
    partition: str
    text: str
    left: Arm | None
    right: Arm | None
    context: list[str] = field(default_factory=list)

    @property
    def frame(self) -> str:
        starts = [a.start for a in (self.left, self.right) if a is not None]
        return min(starts, key=lambda f: int(f.rsplit("_", 1)[1]))


def name(sequence: str, sample: int) -> str:
    return f"{sequence}_{sample:06d}"


TSHIRT = "00001_Tshirt_000000"
TROUSERS = "00002_Trousers_000001"
T, R = TSHIRT, TROUSERS
ROWS = [  # train.csv lists the T-shirt's right-arm step before its first step
    Row("train", "Fold the tshirt from the right side towards the left side only using the "
        "right arm.", None, Arm(name(T, 100), name(T, 130), [24], [20]),
        [name(T, 10), name(T, 60)]),
    Row("train", "Fold the tshirt in half, bottom to top.",
        Arm(name(T, 10), name(T, 40), [0, 1], [10, 11]), Arm(name(T, 15), name(T, 45), [4], [14])),
    Row("test", "Fold the left sleeve towards the inside only using the left arm.",
        Arm(name(T, 60), name(T, 80), [20], [12]), None, [name(T, 10)]),
    Row("train", "Fold the trousers in half, left to right.",
        Arm(name(R, 0), name(R, 30), [0], [4]), Arm(name(R, 0), name(R, 35), [20], [24])),
    Row("train", "Fold the trousers, top side over bottom side.",
        Arm(name(R, 55), name(R, 90), [24, 23], [4, 3]), Arm(name(R, 50), name(R, 85), [20], [0]),
        [name(R, 0), name(R, 40)]),
]
RENDERED = {TSHIRT: [10, 60, 100, 130], TROUSERS: [0, 50, 60, 95]}
SEQUENCES = {TSHIRT: [1, 2, 0], TROUSERS: [3, 4]}  # ROWS of each episode, in time order


def vertices(frame: str) -> np.ndarray:
    """(25, 3) vertices of `frame` in the recording's y-up frame: a 0.5 m square at
    y = 0.02, sliding a little with time so each frame has its own mesh."""
    sample = int(frame.rsplit("_", 1)[1])
    xs = np.linspace(-0.25, 0.25, 5)
    gx, gz = np.meshgrid(xs, xs)
    out = np.stack([gx.ravel(), np.full(25, 0.02), gz.ravel()], axis=1)
    out[:, 0] += 0.001 * sample
    out[:, 1] += 0.0005 * sample * (out[:, 0] > 0)
    return out.astype(np.float32).astype(np.float64)  # as stored


def z_up(points: np.ndarray) -> np.ndarray:
    """Recording (y up) -> z up: (x, y, z) -> (x, -z, y)."""
    return np.stack([points[..., 0], -points[..., 2], points[..., 1]], axis=-1)


def camera_to_world(sequence: str) -> np.ndarray:
    """4 x 4 Blender camera pose (looking down its -z, y up) on a shell around the
    cloth: elevation 60 or 70 degrees, 1.9 m away, looking at the origin (z up)."""
    elevation = math.radians(60.0 if sequence == TSHIRT else 70.0)
    azimuth = math.radians(30.0)
    eye = 1.9 * np.array([math.cos(elevation) * math.cos(azimuth),
                          math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, up, -forward, eye
    return pose


def intrinsics() -> np.ndarray:
    return np.array([[FOCAL, 0.0, SIZE / 2], [0.0, FOCAL, SIZE / 2], [0.0, 0.0, 1.0]])


def camera_matrix(sequence: str) -> np.ndarray:
    """As the renderer stores it: [K 0] @ world_to_camera @ (recording -> z up)."""
    k = np.eye(4)
    k[:3, :3] = intrinsics()
    rot = np.eye(4)
    rot[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    return k @ np.linalg.inv(camera_to_world(sequence)) @ rot


def opencv_camera(sequence: str, points: np.ndarray) -> np.ndarray:
    """Recording-frame points in OpenCV's camera frame (x right, y down, z forward)."""
    world_to_camera = np.linalg.inv(camera_to_world(sequence))
    blender = z_up(points) @ world_to_camera[:3, :3].T + world_to_camera[:3, 3]
    return blender * np.array([1.0, -1.0, -1.0])


def pixels(sequence: str, points: np.ndarray) -> np.ndarray:
    """(k, 2) pixels (u, v) of recording-frame points with pixel centres at +0.5."""
    cam = opencv_camera(sequence, points)
    return FOCAL * cam[:, :2] / cam[:, 2:3] + SIZE / 2 + 0.5


def render(sequence: str, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """(RGB, uint16 depth in mm): a 5 x 5 pixel patch of the cloth's colour and depth
    around each vertex, background black and at BACKGROUND."""
    rgb = np.zeros((SIZE, SIZE, 3), np.uint8)
    depth = np.full((SIZE, SIZE), BACKGROUND, np.uint16)
    points = vertices(frame)
    cam = opencv_camera(sequence, points)
    colour = (200, 60, 40) if sequence == TSHIRT else (40, 80, 200)
    for (u, v), z in zip(pixels(sequence, points), cam[:, 2], strict=True):
        col, row = int(u), int(v)
        rgb[max(row - 2, 0):row + 3, max(col - 2, 0):col + 3] = colour
        depth[max(row - 2, 0):row + 3, max(col - 2, 0):col + 3] = round(z * 1000)
    return rgb, depth


def _cell(arm: Arm | None, part: str) -> str:
    if arm is None:
        return ""  # pandas writes None as an empty cell
    value = getattr(arm, part)
    return str(value)


def _write_csv(path: Path, rows: list[Row]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for index, row in enumerate(rows):
            writer.writerow([index, *(_cell(arm, part) for arm in (row.left, row.right)
                                      for part in ("start", "grip_from", "grip_to", "end")),
                             row.text, "False", "", str(row.context)])


def frames_of(sequence: str) -> list[str]:
    """Every frame the tree has a mesh for: the rows' start and end frames and renders."""
    out = {name(sequence, s) for s in RENDERED[sequence]}
    for row in ROWS:
        for arm in (row.left, row.right):
            if arm is not None and arm.start.startswith(sequence):
                out |= {arm.start, arm.end}
    return sorted(out)


def write_tree(root: Path) -> Path:
    """Write the dataset root (the official `folding` directory) at `root`."""
    for partition in ("train", "test"):
        _write_csv(root / "sequential_actions" / f"{partition}.csv",
                   [r for r in ROWS if r.partition == partition])
    for sequence in (TSHIRT, TROUSERS):
        category = sequence.split("_")[1]
        renders = root / "renders" / category
        for sub in ("colors", "depth", "camera_matrix"):
            (renders / sub).mkdir(parents=True, exist_ok=True)
        np.save(renders / "intrinsics.npy", intrinsics())
        np.save(renders / "camera_matrix" / f"{sequence}.npy", camera_matrix(sequence))
        for sample in RENDERED[sequence]:
            rgb, depth = render(sequence, name(sequence, sample))
            Image.fromarray(rgb).save(renders / "colors" / f"{name(sequence, sample)}.png")
            Image.fromarray(depth).save(renders / "depth" / f"{name(sequence, sample)}.png")
        samples = _v2_group(root / "vr_folding_dataset.zarr" / category).create_group("samples")
        for frame in frames_of(sequence):
            mesh = samples.create_group(frame).create_group("mesh")
            data = vertices(frame).astype(np.float32)
            if ZARR_MAJOR >= 3:
                mesh.create_array("cloth_verts", data=data)
            else:
                mesh.create_dataset("cloth_verts", data=data)
    return root


def _v2_group(path: Path):
    """A new zarr group in format v2, the VR-Folding store's, with zarr 3 or zarr 2."""
    if ZARR_MAJOR >= 3:
        return zarr.open_group(str(path), mode="w", zarr_format=2)
    return zarr.open_group(str(path), mode="w")
