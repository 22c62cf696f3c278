"""Pixel heatmaps: Gaussian training targets, (masked) argmax, rotated crops.

Pixel convention (the harness's, harness/camera.py): a point is (u, v) = (column, row)
in continuous pixel units from the top-left corner of the image, and the pixel at integer
indices [row i, column j] covers [j, j+1) x [i, i+1) with its centre at (j + 0.5, i + 0.5).
Every function here takes and returns points in that convention, so an argmax returns
pixel centres (..., x.5) and `gaussian_target` of a returned point peaks at that pixel.
A heatmap is indexed [..., row, column], i.e. (..., H, W).

The same convention makes the bridge to torch's normalised grid coordinates exact: with
`align_corners=False`, `grid_sample` puts column j's centre at x = (2j + 1) / W - 1, which
is x = 2u / W - 1 for u = j + 0.5 (`uv_to_grid`).

Rotations follow one rule throughout the package (also baselines/common/augment.py): a
positive angle turns image content counter-clockwise as the image is displayed (rows going
down), the way `torch.rot90(x, 1, dims=(-2, -1))` does for 90 degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F

__all__ = [
    "argmax_pixel",
    "argmax_pixels",
    "ccw_rotation",
    "gaussian_target",
    "gaussian_targets",
    "heatmap_cross_entropy",
    "pick_place_cross_entropy",
    "pixel_centres",
    "rotated_crops",
    "uv_to_grid",
]


# -- pixel geometry ----------------------------------------------------------------------


def pixel_centres(height: int, width: int, *, device: torch.device | str | None = None,
                  dtype: torch.dtype = torch.float32) -> tuple[torch.Tensor, torch.Tensor]:
    """(u, v) of every pixel centre as two (H, W) tensors (u = column + 0.5, v = row + 0.5)."""
    us = torch.arange(width, device=device, dtype=dtype) + 0.5
    vs = torch.arange(height, device=device, dtype=dtype) + 0.5
    v, u = torch.meshgrid(vs, us, indexing="ij")
    return u, v


def ccw_rotation(angle_deg: float | torch.Tensor, *, dtype: torch.dtype = torch.float64,
                 device: torch.device | str | None = None) -> torch.Tensor:
    """The 2x2 matrix (or (..., 2, 2) for a tensor of angles) that turns (u, v) offsets
    counter-clockwise as displayed: with v pointing down this is the standard rotation
    matrix of -angle, so (1, 0) (right) goes to (0, -1) (up) at 90 degrees."""
    a = torch.as_tensor(angle_deg, dtype=dtype, device=device) * (math.pi / 180.0)
    c, s = torch.cos(a), torch.sin(a)
    return torch.stack([torch.stack([c, s], -1), torch.stack([-s, c], -1)], -2)


def uv_to_grid(points_uv: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """(..., 2) pixel points -> `grid_sample` coordinates (align_corners=False)."""
    scale = torch.tensor([2.0 / width, 2.0 / height], dtype=points_uv.dtype,
                         device=points_uv.device)
    return points_uv * scale - 1.0


# -- targets -------------------------------------------------------------------------------


def gaussian_target(points_uv: Sequence[float] | Sequence[Sequence[float]] | torch.Tensor,
                    height: int, width: int, sigma_px: float = 5.0, *,
                    device: torch.device | str | None = None) -> torch.Tensor:
    """An (H, W) float32 target heatmap with a peak of exactly 1 at each point.

    `points_uv` is one (u, v) point or (K, 2) points, all inside the image. Each point gets
    an isotropic Gaussian of `sigma_px` pixels, divided by its value at the pixel that
    contains the point (the nearest pixel centre), so that pixel is exactly 1 even for a
    sub-pixel point. Several points are an equal-weight mixture combined by the *maximum*
    over points, not a normalised sum: with the maximum every point's peak stays exactly 1
    however close the points are (a sum lifts overlapping peaks unequally and, after
    normalising, pulls the maximum between the points, so an argmax could miss both). With
    well separated points the two agree.

    Points outside the image raise ValueError: their peak is not on the map, and silently
    clipping a label (e.g. one an augmentation moved out of frame) would teach a wrong pixel.
    """
    pts = torch.as_tensor(points_uv, dtype=torch.float64, device=device).reshape(-1, 2)
    if pts.shape[0] == 0:
        raise ValueError("gaussian_target needs at least one point")
    if sigma_px <= 0:
        raise ValueError(f"sigma_px must be positive (got {sigma_px})")
    inside = ((pts[:, 0] >= 0) & (pts[:, 0] < width) & (pts[:, 1] >= 0)
              & (pts[:, 1] < height))
    if not bool(inside.all()):
        bad = pts[~inside][0].tolist()
        raise ValueError(f"point (u, v) = ({bad[0]:g}, {bad[1]:g}) is outside the "
                         f"{width}x{height} image")
    u, v = pixel_centres(height, width, device=pts.device, dtype=torch.float64)
    # Squared distance to each point minus that from its own pixel centre: 0 at the peak.
    peak = torch.floor(pts) + 0.5
    d2 = ((u[None] - pts[:, 0, None, None]) ** 2 + (v[None] - pts[:, 1, None, None]) ** 2
          - ((peak - pts) ** 2).sum(-1)[:, None, None])
    maps = torch.exp(-d2 / (2.0 * sigma_px**2))
    return maps.amax(0).to(torch.float32)


def gaussian_targets(points_uv: Sequence[torch.Tensor] | torch.Tensor, height: int,
                     width: int, sigma_px: float = 5.0) -> torch.Tensor:
    """(B, H, W) targets, one per item of `points_uv` ((B, 2), (B, K, 2), or a list of
    (K_b, 2) tensors when the number of points varies)."""
    return torch.stack([gaussian_target(p, height, width, sigma_px) for p in points_uv])


def heatmap_cross_entropy(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """(B, H, W) logits and (B, H, W) non-negative targets -> (B,) cross-entropy of a
    softmax over each map's pixels against its target normalised to sum 1.

    A Gaussian target (`gaussian_targets`) makes this CLIPort's one-hot pixel cross-entropy
    with the label spread over a few pixels. Unlike a per-pixel BCE averaged over the map
    (about 0.005-0.02 whatever the map, as most pixels are far from the point), it is on
    the scale of a cross-entropy over classes, so a pick loss of that kind does not drown
    it; its minimum is the target's entropy, not 0.
    """
    if logits.shape != targets.shape or logits.ndim != 3:
        raise ValueError(f"logits and targets must both be (B, H, W) (got "
                         f"{tuple(logits.shape)} and {tuple(targets.shape)})")
    probs = targets.flatten(1).float()
    probs = probs / probs.sum(1, keepdim=True).clamp(min=1e-12)
    return -(probs * F.log_softmax(logits.flatten(1).float(), 1)).sum(1)


def pick_place_cross_entropy(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """The recipe's loss of a (B, 2, H, W) pick-and-place pair of heatmaps against (B, 2,
    H, W) targets: the pick map's `heatmap_cross_entropy` plus the place map's, each
    averaged over the batch (the sum, as a pick loss and a place loss are added in Deng's
    and CLIPort's losses)."""
    return (heatmap_cross_entropy(logits[:, 0], targets[:, 0]).mean()
            + heatmap_cross_entropy(logits[:, 1], targets[:, 1]).mean())


# -- read-out ------------------------------------------------------------------------------


def argmax_pixels(heatmaps: torch.Tensor, masks: torch.Tensor | None = None) -> torch.Tensor:
    """(B, H, W) heatmaps -> (B, 2) float (u, v) pixel centres of each map's maximum.

    With `masks` ((B, H, W) bool, e.g. the cloth mask), the argmax is taken first over the
    whole map and then, if it falls off the mask, snapped to the nearest mask pixel
    (Euclidean distance between pixel centres; ties go to the first in row-major order).
    This is BiFold's read-out, "the pick snapped to the nearest cloth-mask pixel",
    taken literally: the network's choice is kept where it is valid and moved as little as
    possible otherwise, rather than replaced by the best-scoring mask pixel, which may lie
    elsewhere on the cloth. A map whose mask is empty (no cloth in view) is not snapped.
    Ties between equal maxima go to the first in row-major order.
    """
    if heatmaps.ndim != 3:
        raise ValueError(f"heatmaps must be (B, H, W) (got {tuple(heatmaps.shape)})")
    b, h, w = heatmaps.shape
    flat = heatmaps.reshape(b, h * w)
    index = flat.argmax(1)
    if masks is not None:
        if masks.shape != heatmaps.shape or masks.dtype != torch.bool:
            raise ValueError(f"masks must be bool {tuple(heatmaps.shape)} "
                             f"(got {masks.dtype} {tuple(masks.shape)})")
        mflat = masks.reshape(b, h * w)
        rows, cols = torch.div(index, w, rounding_mode="floor"), index % w
        r = torch.arange(h, device=heatmaps.device)[None, :, None]
        c = torch.arange(w, device=heatmaps.device)[None, None, :]
        d2 = ((r - rows[:, None, None]) ** 2 + (c - cols[:, None, None]) ** 2).reshape(b, -1)
        big = torch.iinfo(d2.dtype).max
        nearest = d2.masked_fill(~mflat, big).argmin(1)  # argmin returns the first minimum
        use = mflat.any(1) & ~mflat.gather(1, index[:, None])[:, 0]
        index = torch.where(use, nearest, index)
    rows, cols = torch.div(index, w, rounding_mode="floor"), index % w
    return torch.stack([cols, rows], 1).to(torch.float32) + 0.5


def argmax_pixel(heatmap: torch.Tensor, mask: torch.Tensor | None = None
                 ) -> tuple[float, float]:
    """(H, W) heatmap -> the (u, v) pixel centre of its maximum, snapped onto `mask` ((H, W)
    bool) if given: see `argmax_pixels`."""
    masks = None if mask is None else torch.as_tensor(mask)[None]
    u, v = argmax_pixels(heatmap[None], masks)[0].tolist()
    return u, v


def pixel_softmax(logits: torch.Tensor, start_dim: int = 0) -> torch.Tensor:
    """One softmax over every element from `start_dim` on, in the input's shape.

    The distribution a heatmap trained with `heatmap_cross_entropy` (or CLIPort's one-hot
    loss over rotations and pixels) stands for: what the picture hooks draw.
    """
    return torch.softmax(logits.flatten(start_dim), -1).reshape(logits.shape)


# -- CLIPort transport ---------------------------------------------------------------------


def _cpu64(values: Sequence[float] | torch.Tensor) -> torch.Tensor:
    if isinstance(values, torch.Tensor):
        return values.detach().to("cpu", torch.float64)
    return torch.tensor(values, dtype=torch.float64)


def rotated_crops(features: torch.Tensor, centres_uv: torch.Tensor, size: int,
                  angles_deg: Sequence[float] | torch.Tensor, *, mode: str = "bilinear",
                  padding_mode: str = "zeros") -> torch.Tensor:
    """Square crops of `features` around `centres_uv`, one per angle: (B, A, C, size, size).

    features: (B, C, H, W); centres_uv: (B, 2) pixel points; angles_deg: (A,) angles.
    Crop pixel [p, q] samples `features` at centre + R(angle)^-1 d, where
    d = (q + 0.5 - size/2, p + 0.5 - size/2) is its offset from the crop centre and R is
    `ccw_rotation`: the crop at +angle shows the content turned counter-clockwise by the
    angle (at 90 degrees exactly `torch.rot90` of the 0-degree crop, if the sample points
    are pixel centres: an odd `size` about a pixel centre or an even one about a corner).
    This is the rotated query of CLIPort's transport (Shridhar et al., 2021). Sampling is
    `grid_sample(mode, padding_mode, align_corners=False)`, so values outside the map are 0
    by default; gradients flow to `features`.
    """
    if features.ndim != 4:
        raise ValueError(f"features must be (B, C, H, W) (got {tuple(features.shape)})")
    b, ch, h, w = features.shape
    # theta is built on the CPU in float64 (tiny), then moved to the features' device
    centres = _cpu64(centres_uv).reshape(b, 2)
    angles = _cpu64(angles_deg).reshape(-1)
    a = angles.shape[0]
    # Sampling offset (pixels) = R^-1 d = ccw_rotation(-angle) d; in grid units both the
    # output offset (d = x_out * size / 2) and the source (u = (x_in + 1) * W / 2) scale.
    rot = ccw_rotation(-angles)  # (A, 2, 2)
    scale_in = torch.tensor([2.0 / w, 2.0 / h], dtype=torch.float64)
    linear = scale_in[None, :, None] * rot * (size / 2.0)  # (A, 2, 2)
    shift = uv_to_grid(centres, h, w)  # (B, 2)
    theta = torch.cat([linear[None].expand(b, a, 2, 2),
                       shift[:, None, :, None].expand(b, a, 2, 1)], -1)
    theta = theta.reshape(b * a, 2, 3).to(device=features.device, dtype=features.dtype)
    grid = F.affine_grid(theta, [b * a, ch, size, size], align_corners=False)
    src = features[:, None].expand(b, a, ch, h, w).reshape(b * a, ch, h, w)
    out = F.grid_sample(src, grid, mode=mode, padding_mode=padding_mode, align_corners=False)
    return out.reshape(b, a, ch, size, size)
