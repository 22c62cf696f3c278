"""The radius graph on a batch of sampled points, as the edge GNN takes it.

Points come padded to the same count (baselines/deng/points.py `pad_points`), so a batch
is two tensors, (B, N, 3) points and (B, N) valid, and DataLoader's default collation
works. The graph is built here, in torch, with `torch.cdist` on each sample's N = 200
points (40,000 distances: cheaper than any tree at this size, and on the model's device):

    nodes        the valid points of every sample, concatenated (compact numbering)
    x            their xyz, centred on their own sample's mean
    edge_index   (2, E) source, target: every ordered pair of distinct valid points of one
                 sample within `radius` (inclusive) of each other, both directions
    edge_attr    (E, 4) [dx, dy, dz, |d|], d = x[source] - x[target]
    batch        (M,) the sample of each node
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class Graph:
    """A batch of graphs in compact numbering. `valid` ((B, N)) maps the nodes back to
    their (sample, slot) places: node k is the k-th True entry of `valid`, row-major."""

    x: torch.Tensor
    edge_index: torch.Tensor
    edge_attr: torch.Tensor
    batch: torch.Tensor
    valid: torch.Tensor
    num_graphs: int


def centred(points: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """(B, N, 3) points minus their sample's mean over the valid ones (invalid: 0)."""
    weights = valid.to(points.dtype)[..., None]
    mean = (points * weights).sum(1, keepdim=True) / weights.sum(1, keepdim=True).clamp(min=1)
    return (points - mean) * weights


def radius_graph(points: torch.Tensor, valid: torch.Tensor, radius: float) -> Graph:
    """The batch's graph (module docstring) from (B, N, 3) points and (B, N) valid."""
    if points.ndim != 3 or points.shape[-1] != 3 or valid.shape != points.shape[:2]:
        raise ValueError(f"points must be (B, N, 3) with valid (B, N); got "
                         f"{tuple(points.shape)} and {tuple(valid.shape)}")
    b, n, _ = points.shape
    valid = valid.to(torch.bool)
    x_padded = centred(points, valid)
    near = torch.cdist(x_padded, x_padded) <= radius
    near &= valid[:, :, None] & valid[:, None, :]
    near &= ~torch.eye(n, dtype=torch.bool, device=points.device)
    sample, source, target = near.nonzero(as_tuple=True)
    compact = torch.cumsum(valid.reshape(-1), 0) - 1  # padded slot -> node number
    flat_source, flat_target = sample * n + source, sample * n + target
    edge_index = torch.stack([compact[flat_source], compact[flat_target]])
    d = x_padded[sample, source] - x_padded[sample, target]
    edge_attr = torch.cat([d, d.norm(dim=-1, keepdim=True)], -1)
    batch = torch.arange(b, device=points.device).repeat_interleave(valid.sum(1))
    return Graph(x=x_padded[valid], edge_index=edge_index, edge_attr=edge_attr, batch=batch,
                 valid=valid, num_graphs=b)
