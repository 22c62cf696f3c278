"""The graph's points, from an observation's masked depth (numpy only).

    masked metric depth --(the observation's camera)--> world points
        --> voxel grid (one point per occupied voxel: the mean of its points)
        --> farthest point sampling to `num_points` (all of them when fewer)

The point-cloud steps are numpy, not open3d (`open3d-cpu`): its wheel installs but does not
import on a machine without the system library libusb-1.0 (`ImportError: libusb-1.0.so.0`),
which is outside pip's reach. Both steps are short here and do what open3d's
`voxel_down_sample` (the mean of each voxel's points) and `farthest_point_down_sample`
(start at the first point) do, deterministically: voxels are ordered by their integer grid
key, and the sampling starts at the first of them.

Also here: the pick label (the sampled point nearest the demonstrated pick) and the way
back from a point to a pixel, both through the same camera (harness/camera.py).
"""

from __future__ import annotations

import numpy as np

from harness.camera import Camera

__all__ = ["cloth_points", "depth_channels", "farthest_points", "graph_points",
           "nearest_point", "pad_points", "pixel_point", "points_to_pixels",
           "snap_to_mask", "voxel_downsample"]


def cloth_points(depth: np.ndarray, mask: np.ndarray, camera: Camera) -> np.ndarray:
    """(M, 3) float64 world points of the masked pixels with a finite, positive depth.

    An empty mask gives the whole (finite) depth image instead, so that a frame with no
    visible cloth still has a graph (of the table) rather than none.
    """
    depth = np.asarray(depth, np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    chosen = valid & np.asarray(mask, bool)
    if not chosen.any():
        chosen = valid
    rows, cols = np.nonzero(chosen)
    uv = np.stack([cols + 0.5, rows + 0.5], axis=-1)
    return camera.pixel_to_world(uv, depth[rows, cols])


def voxel_downsample(points: np.ndarray, voxel_size: float, origin: str = "world"
                     ) -> np.ndarray:
    """One point per occupied voxel of side `voxel_size`: the mean of the points in it,
    ordered by the voxel's integer grid key. `origin` "world" puts the cells at multiples
    of voxel_size; "min_bound" starts them half a voxel below the cloud's minimum, as
    open3d's `voxel_down_sample` does (the official code's)."""
    if voxel_size <= 0:
        raise ValueError(f"voxel_size must be positive (got {voxel_size})")
    points = np.asarray(points, np.float64).reshape(-1, 3)
    if len(points) == 0:
        return points
    if origin == "min_bound":
        grid = np.floor((points - (points.min(axis=0) - voxel_size / 2)) / voxel_size)
        grid = grid.astype(np.int64)
    else:
        grid = np.floor(points / voxel_size).astype(np.int64)
    grid -= grid.min(axis=0)
    extent = grid.max(axis=0) + 1
    # one integer per voxel, ordered as the (x, y, z) grid keys are (np.unique on rows is
    # several times slower)
    keys = (grid[:, 0] * extent[1] + grid[:, 1]) * extent[2] + grid[:, 2]
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, points)
    return sums / counts[:, None]


def farthest_points(points: np.ndarray, count: int, start: int = 0,
                    repeat: bool = False) -> np.ndarray:
    """`count` points by farthest point sampling from point `start`. With no more than
    `count` points: every point (in order), or with `repeat` `count` points all the same,
    as the official `fps` (utils/graph.py) gives them: once every point is taken, every
    distance is 0 and the argmax is the first point, taken again until `count`."""
    points = np.asarray(points, np.float64).reshape(-1, 3)
    if count < 1:
        raise ValueError(f"count must be at least 1 (got {count})")
    if len(points) == 0 or (len(points) <= count and not repeat):
        return points.copy()
    chosen = np.zeros(count, np.int64)
    chosen[0] = start
    nearest = np.sum((points - points[start]) ** 2, axis=1)
    for i in range(1, count):
        chosen[i] = int(np.argmax(nearest))
        nearest = np.minimum(nearest, np.sum((points - points[chosen[i]]) ** 2, axis=1))
    return points[chosen]


def graph_points(depth: np.ndarray, mask: np.ndarray, camera: Camera, voxel_size: float,
                 num_points: int, voxel_origin: str = "world",
                 rng: np.random.Generator | None = None, repeat: bool = False
                 ) -> np.ndarray:
    """The (n <= num_points, 3) world points the graph is built on; `rng` draws the
    sampling's first voxel (the official code's random start), None starts at the first;
    `repeat` fills num_points when there are fewer voxels (`farthest_points`)."""
    voxels = voxel_downsample(cloth_points(depth, mask, camera), voxel_size, voxel_origin)
    start = int(rng.integers(len(voxels))) if rng is not None and len(voxels) else 0
    return farthest_points(voxels, num_points, start, repeat)


def pad_points(points: np.ndarray, num_points: int) -> tuple[np.ndarray, np.ndarray]:
    """((num_points, 3) float32 points, zeros after the n given; (num_points,) valid)."""
    n = len(points)
    if n > num_points:
        raise ValueError(f"{n} points do not fit {num_points} slots")
    padded = np.zeros((num_points, 3), np.float32)
    padded[:n] = points
    return padded, np.arange(num_points) < n


def pixel_point(uv: np.ndarray, depth: np.ndarray, camera: Camera) -> np.ndarray:
    """The world point under pixel `uv` ((2,) in the (u, v) convention), at its depth."""
    return camera.pixel_to_world(np.asarray(uv, np.float64), depth)


def nearest_point(points: np.ndarray, target: np.ndarray) -> int:
    """The index of the point (of (n, 3)) nearest `target` (3,): the pick label."""
    if len(points) == 0:
        raise ValueError("no points to choose from")
    return int(np.argmin(np.sum((np.asarray(points) - np.asarray(target)) ** 2, axis=1)))


def points_to_pixels(points: np.ndarray, camera: Camera) -> np.ndarray:
    """(..., 3) world points -> (..., 2) (u, v) pixels, clipped into the image."""
    uv = camera.world_to_pixel(np.asarray(points, np.float64))
    return np.clip(uv, 0.0, np.array([camera.width, camera.height]) - 1e-6)


def snap_to_mask(uv: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """`uv` if its pixel is on the mask, else the centre of the nearest mask pixel (a
    voxel's mean can fall just off a cloth edge); `uv` itself when the mask is empty."""
    mask = np.asarray(mask, bool)
    col, row = int(np.floor(uv[0])), int(np.floor(uv[1]))
    if not mask.any() or mask[row, col]:
        return np.asarray(uv, np.float64)
    rows, cols = np.nonzero(mask)
    centres = np.stack([cols + 0.5, rows + 0.5], axis=-1)
    return centres[int(np.argmin(np.sum((centres - uv) ** 2, axis=1)))]


def depth_channels(depth: np.ndarray, mask: np.ndarray, camera: Camera,
                   kind: str = "mask_height") -> np.ndarray:
    """(C, H, W) float32 input of the depth ViT.

    "mask_height" (ours, C = 2): the mask, and the masked height above the table in
    centimetres. Deng et al. fed the masked depth, where a cloth's relief is a change of
    about 1 %; the camera looks straight down from `eye_height`, so the height above the
    table is eye_height - depth exactly, and in centimetres a fold is a change of about 1
    at unit scale. "masked_depth" (the official code's, C = 1): the metric depth on the
    cloth, 0 elsewhere (utils/dataset.py `preprocess`).
    """
    mask = np.asarray(mask, bool)
    if kind == "masked_depth":
        depth = np.asarray(depth, np.float64)
        return np.where(mask & np.isfinite(depth), depth, 0.0).astype(np.float32)[None]
    height = (camera.eye_height - np.asarray(depth, np.float64)) * 100.0
    height = np.where(mask & np.isfinite(height), height, 0.0)
    return np.stack([mask.astype(np.float32), height.astype(np.float32)])
