"""The graph encoder: a VCD-style edge GNN (an encoder, then message-passing blocks).

Deng et al. took this encoder from a cloth-dynamics model (VCD: nodes and edges encoded by
MLPs, then blocks that update every edge from its two nodes, every node from the sum of
its incoming edges, and a global vector from the means, each with a residual) and froze
it. Here it is trained end to end by default, or loaded from a file and frozen
(`DengConfig.graph_encoder`). The blocks are torch_geometric's `MetaLayer` with its
`scatter` (pure torch; no compiled torch-scatter needed).
"""

from __future__ import annotations

from pathlib import Path

import torch
from safetensors.torch import load_file, save
from torch import nn
from torch_geometric.nn import MetaLayer
from torch_geometric.utils import scatter

from baselines.deng.graph import Graph
from harness.util.atomic_files import atomic_write

NODE_INPUT = 3  # centred xyz
EDGE_INPUT = 4  # dx, dy, dz, |d|


def mlp(inputs: int, width: int, outputs: int) -> nn.Sequential:
    """Two hidden layers of `width`, ReLU (VCD's MLPs)."""
    return nn.Sequential(nn.Linear(inputs, width), nn.ReLU(), nn.Linear(width, width),
                         nn.ReLU(), nn.Linear(width, outputs))


class EdgeUpdate(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.mlp = mlp(4 * dim, dim, dim)

    def forward(self, src: torch.Tensor, dst: torch.Tensor, edge_attr: torch.Tensor,
                u: torch.Tensor, batch: torch.Tensor | None) -> torch.Tensor:
        return self.mlp(torch.cat([src, dst, edge_attr, u[batch]], 1))


class NodeUpdate(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.mlp = mlp(3 * dim, dim, dim)

    def forward(self, x: torch.Tensor, edge_index: torch.Tensor, edge_attr: torch.Tensor,
                u: torch.Tensor, batch: torch.Tensor) -> torch.Tensor:
        incoming = scatter(edge_attr, edge_index[1], 0, dim_size=x.shape[0], reduce="sum")
        return self.mlp(torch.cat([x, incoming, u[batch]], 1))


class GlobalUpdate(nn.Module):
    def __init__(self, dim: int) -> None:
        super().__init__()
        self.mlp = mlp(3 * dim, dim, dim)

    def forward(self, x: torch.Tensor, edge_index: torch.Tensor, edge_attr: torch.Tensor,
                u: torch.Tensor, batch: torch.Tensor) -> torch.Tensor:
        size = u.shape[0]
        nodes = scatter(x, batch, 0, dim_size=size, reduce="mean")
        edges = scatter(edge_attr, batch[edge_index[0]], 0, dim_size=size, reduce="mean")
        return self.mlp(torch.cat([u, nodes, edges], 1))


class EdgeGNN(nn.Module):
    """Graph -> (M, dim) node embeddings after `blocks` residual message-passing blocks."""

    def __init__(self, dim: int, blocks: int) -> None:
        super().__init__()
        self.dim = dim
        self.node_encoder = mlp(NODE_INPUT, dim, dim)
        self.edge_encoder = mlp(EDGE_INPUT, dim, dim)
        self.blocks = nn.ModuleList(
            MetaLayer(EdgeUpdate(dim), NodeUpdate(dim), GlobalUpdate(dim))
            for _ in range(blocks))

    def forward(self, graph: Graph) -> torch.Tensor:
        x = self.node_encoder(graph.x)
        e = self.edge_encoder(graph.edge_attr)
        u = x.new_zeros(graph.num_graphs, self.dim)
        for block in self.blocks:
            dx, de, du = block(x, graph.edge_index, e, u, graph.batch)
            x, e, u = x + dx, e + de, u + du
        return x


def save_encoder(encoder: EdgeGNN, path: str | Path) -> None:
    """Write the encoder's weights (what `graph_encoder="pretrained"` loads)."""
    tensors = {k: v.detach().cpu().contiguous() for k, v in encoder.state_dict().items()}
    with atomic_write(path) as handle:  # whole or absent, and the umask's mode (save_file: 0600)
        handle.write(save(tensors))


def load_encoder(encoder: EdgeGNN, path: str | Path) -> EdgeGNN:
    """Load weights saved by `save_encoder` (strictly: same dim and blocks), or VCD's own
    torch file (the official repo's train/vsbl_edge_best.pth: its "encoder" and
    "processor" state dicts, renamed by baselines/deng/official.py `vcd_names`), and
    freeze them."""
    if not str(path) or not Path(path).is_file():
        raise FileNotFoundError(f"no graph encoder weights at {str(path)!r} "
                                "(graph_encoder_path: a save_encoder safetensors file or "
                                "VCD's vsbl_edge_best.pth)")
    path = Path(path)
    if path.suffix == ".safetensors":
        encoder.load_state_dict(load_file(str(path)))
    else:
        encoder.load_state_dict(vcd_state(encoder, path))
    encoder.requires_grad_(False)
    return encoder


def vcd_state(encoder: EdgeGNN, path: Path) -> dict[str, torch.Tensor]:
    """Our encoder's state_dict from VCD's file: {"encoder": {...}, "processor": {...}}
    read with torch's weights-only unpickler, flattened and renamed."""
    from baselines.common.official_weights import OfficialWeightsError, convert_state_dict
    from baselines.deng.official import vcd_names

    loaded = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(loaded, dict) or not all(isinstance(loaded.get(k), dict)
                                               for k in ("encoder", "processor")):
        raise OfficialWeightsError(f"{path}: not VCD's encoder file (no 'encoder' and "
                                   "'processor' state dicts)")
    flat = {f"{part}.{name}": tensor for part, state in loaded.items()
            if isinstance(state, dict) for name, tensor in state.items()
            if isinstance(tensor, torch.Tensor)}
    return convert_state_dict(flat, vcd_names(), encoder, source=str(path))
