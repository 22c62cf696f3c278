"""Augmentation that moves pixel labels with the images: small rotations and shifts.

A pure function of its inputs and a seed (nothing is mutated, no global RNG is touched),
so a Dataset can call it from any worker and get the same sample for the same seed.

One rigid transform is drawn per sample, a rotation about the image centre of up to
`max_rotation_deg` (default 5) and a shift of up to `max_shift_px` (default 5) per axis,
and applied to every image of a stack (the frame, its context keyframes and subgoals) and
to the pixel labels. Points use the package's pixel convention and rotation sense
(baselines/common/heatmaps.py): (u, v) = (column, row) with pixel centres at +0.5, and a
positive angle turns content counter-clockwise as displayed.

Images are resampled with `torch.nn.functional.grid_sample`, by dtype:
    uint8 (RGB)     bilinear, rounded back to uint8, edge pixels repeated outside
    float (depth)   nearest, edge pixels repeated outside
    bool (masks)    nearest, False outside
Depth is resampled nearest, not bilinear: blending a cloth edge with the table would
invent depths at neither surface (flying pixels), which the harness would then turn into
pick heights. Repeating the edge fills the uncovered border with the table, which is what
surrounds the cloth in every frame.

Options for reproducing another code's augmentation (BiFold's official processor,
baselines/bifold/data.py): `draw_interval_transform` draws the angle and both shifts from
one half-open interval [low, high), and `transform_images` can resample uint8 images
nearest with a constant fill for the uncovered border (`uint8_mode`, `uint8_fill`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from baselines.common.heatmaps import ccw_rotation

__all__ = ["draw_interval_transform", "draw_transform", "transform_images",
           "transform_points"]


def draw_transform(rng: np.random.Generator | int, max_rotation_deg: float = 5.0,
                   max_shift_px: float = 5.0) -> tuple[float, tuple[float, float]]:
    """(angle_deg, (du, dv)) drawn uniformly from [-max, max] each."""
    rng = np.random.default_rng(rng)
    angle = float(rng.uniform(-max_rotation_deg, max_rotation_deg))
    du, dv = rng.uniform(-max_shift_px, max_shift_px, size=2)
    return angle, (float(du), float(dv))


def draw_interval_transform(rng: np.random.Generator | int, low: float, high: float
                            ) -> tuple[float, tuple[float, float]]:
    """(angle_deg, (du, dv)), each drawn uniformly from [low, high), in that order."""
    rng = np.random.default_rng(rng)
    angle, du, dv = rng.uniform(low, high, size=3)
    return float(angle), (float(du), float(dv))


def _forward_matrix(angle_deg: float, shift_uv: Sequence[float], height: int,
                    width: int) -> np.ndarray:
    """The 2x3 pixel-space map p -> R (p - c) + c + shift, c the image centre."""
    rot = ccw_rotation(angle_deg).numpy()
    centre = np.array([width / 2.0, height / 2.0])
    return np.concatenate([rot, (centre - rot @ centre + np.asarray(shift_uv))[:, None]], 1)


def transform_points(points_uv: np.ndarray, angle_deg: float, shift_uv: Sequence[float],
                     height: int, width: int) -> np.ndarray:
    """(..., 2) points moved by the rotation about the image centre, then the shift."""
    pts = np.asarray(points_uv, dtype=np.float64)
    m = _forward_matrix(angle_deg, shift_uv, height, width)
    return (pts @ m[:, :2].T + m[:, 2]).astype(np.float32)


# float32, not float64: resampling is most of a sample's data cost (four frames with
# context); one 224 x 224 RGB frame took 3.3 ms in float32 and 7.7 ms in float64 on one
# core here. uint8 images round back to the same values but for rare half-way ties; depth
# is resampled "nearest", so it keeps its values exactly.
RESAMPLE_DTYPE = torch.float32


def _theta(angle_deg: float, shift_uv: Sequence[float], height: int,
           width: int) -> torch.Tensor:
    """`affine_grid` theta: output grid coordinates -> input grid coordinates, the inverse
    of the forward pixel map conjugated by pixel <-> grid scaling (x = 2u / W - 1)."""
    m = np.vstack([_forward_matrix(angle_deg, shift_uv, height, width), [0.0, 0.0, 1.0]])
    to_grid = np.array([[2.0 / width, 0.0, -1.0], [0.0, 2.0 / height, -1.0], [0, 0, 1.0]])
    theta = to_grid @ np.linalg.inv(m) @ np.linalg.inv(to_grid)
    return torch.from_numpy(theta[:2]).to(RESAMPLE_DTYPE)[None]


def _resample(image: np.ndarray, theta: torch.Tensor, uint8_mode: str = "bilinear",
              uint8_fill: float | None = None) -> np.ndarray:
    h, w = image.shape[:2]
    fill = 0.0
    if image.dtype == np.bool_:
        mode, padding = "nearest", "zeros"
    elif image.dtype == np.uint8:
        mode, padding = uint8_mode, "border" if uint8_fill is None else "zeros"
        fill = 0.0 if uint8_fill is None else float(uint8_fill)
    elif image.dtype.kind == "f":
        mode, padding = "nearest", "border"
    else:
        raise ValueError(f"cannot augment a {image.dtype} image (uint8, float or bool only)")
    x = torch.from_numpy(np.ascontiguousarray(image)).to(RESAMPLE_DTYPE)
    chw = x.reshape(h, w, -1).permute(2, 0, 1)[None]
    grid = F.affine_grid(theta, [1, chw.shape[1], h, w], align_corners=False)
    if fill:  # a constant border: sample the offset image with zeros outside
        chw = chw - fill
    out = F.grid_sample(chw, grid, mode=mode, padding_mode=padding, align_corners=False)
    if fill:
        out = out + fill
    out = out[0].permute(1, 2, 0).reshape(image.shape).numpy()
    if image.dtype == np.bool_:
        return out > 0.5
    if image.dtype == np.uint8:
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)
    return out.astype(image.dtype)


UINT8_MODES = ("bilinear", "nearest")


def transform_images(images: Sequence[np.ndarray], angle_deg: float,
                     shift_uv: Sequence[float], *, uint8_mode: str = "bilinear",
                     uint8_fill: float | None = None) -> tuple[np.ndarray, ...]:
    """Every (H, W) or (H, W, C) image resampled under the same rotation and shift.

    uint8 images are resampled `uint8_mode` ("bilinear" or "nearest"), their uncovered
    border the repeated edge, or the constant `uint8_fill` where one is given."""
    if uint8_mode not in UINT8_MODES:
        raise ValueError(f"uint8_mode must be one of {', '.join(UINT8_MODES)} "
                         f"(got {uint8_mode!r})")
    if not images:
        return ()
    h, w = images[0].shape[:2]
    for i, im in enumerate(images):
        if im.shape[:2] != (h, w):
            raise ValueError(f"image {i} is {im.shape[:2]}, image 0 {(h, w)}")
    theta = _theta(angle_deg, shift_uv, h, w)
    return tuple(_resample(im, theta, uint8_mode, uint8_fill) for im in images)
