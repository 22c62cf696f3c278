"""Settled initial cloth states, cached on disk so every method starts from the same cloth.

A start is (mesh kind, width, height, rotation, shift, appearance seed, SimConfig): the
canonical mesh from `make_cloth_mesh`, `placed` into the episode's pose, dropped and
settled in the simulator. The settled positions go to `<cache_dir>/<key>.npz` (atomic:
temp file + os.replace), key = hash of every parameter. A rollout then loads
`mesh.with_vertices(settled)`: the settled cloth is flat to within millimetres, so using it
as the springs' rest shape (PyBullet takes rest lengths from the OBJ) keeps the material.

The settling always runs in a fresh process (`run_isolated`): simulating in the caller's
process would make its next episode differ from one that found the state in the cache.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from harness.sim.config import SimConfig
from harness.sim.garments import make_cloth_mesh
from harness.sim.isolation import run_isolated
from harness.sim.mesh import ClothMesh, placed
from harness.util.atomic_files import atomic_write
from harness.util.cache_files import BadEntry, read_npz_entry
from harness.util.jsonvalues import parameters_digest

CACHE_FORMAT = 1  # bump when the settling procedure changes meaning


@dataclass(frozen=True)
class InitialStateSpec:
    """Everything that decides an episode's starting cloth (besides the SimConfig)."""

    kind: str
    width: float
    height: float
    rotation_deg: float = 0.0
    shift: tuple[float, float] = (0.0, 0.0)
    appearance_seed: int = 0

    def placed_mesh(self, config: SimConfig) -> ClothMesh:
        """The canonical mesh in this start's pose, before settling."""
        mesh = make_cloth_mesh(self.kind, self.width, self.height, config.vertices_per_side)
        return placed(mesh, self.rotation_deg, (float(self.shift[0]), float(self.shift[1])))


class ClothSetupLike(Protocol):
    """What `initial_cloth` reads from a task's cloth description (tasks.plan.ClothSetup)."""

    kind: str
    width_m: float
    height_m: float
    rotation_deg: float
    shift_m: tuple[float, float]
    appearance_seed: int


def cache_key(spec: InitialStateSpec, config: SimConfig) -> str:
    """Every parameter of the start; `config.key()` carries the simulator's revision."""
    return parameters_digest({"format": CACHE_FORMAT, "spec": asdict(spec),
                              "sim": config.key()})[:24]


def _settle_job(spec: InitialStateSpec, config: SimConfig) -> np.ndarray:
    from harness.sim.pybullet_backend import PyBulletClothSim

    with PyBulletClothSim(config) as sim:
        sim.load_cloth(spec.placed_mesh(config), appearance_seed=spec.appearance_seed)
        sim.settle()
        return sim.positions()


def settled_positions(spec: InitialStateSpec, config: SimConfig,
                      cache_dir: str | Path | None) -> np.ndarray:
    """(N, 3) settled positions of `spec`, from the cache or computed (and cached)."""
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f"{cache_key(spec, config)}.npz"
        vertices = len(spec.placed_mesh(config).vertices)

        def read(data: np.lib.npyio.NpzFile) -> np.ndarray:
            positions = np.array(data["positions"], dtype=np.float64)
            if positions.shape != (vertices, 3) or not np.isfinite(positions).all():
                raise BadEntry(f"positions of shape {positions.shape}, expected "
                               f"{(vertices, 3)}")
            return positions

        cached = read_npz_entry(path, read)
        if cached is not None:
            return cached
    positions = run_isolated(_settle_job, spec, config)
    if path is not None:
        with atomic_write(path) as handle:
            np.savez(handle, positions=positions)
    return positions


def settled_initial_state(spec: InitialStateSpec, config: SimConfig,
                          cache_dir: str | Path | None) -> ClothMesh:
    """The start's mesh with its settled positions as vertices: pass it to load_cloth."""
    mesh = spec.placed_mesh(config)
    return mesh.with_vertices(settled_positions(spec, config, cache_dir))


def initial_cloth(cloth: ClothSetupLike, config: SimConfig,
                  cache_dir: str | Path | None) -> ClothMesh:
    """`settled_initial_state` for a task's cloth description (a tasks.plan.ClothSetup)."""
    spec = InitialStateSpec(kind=cloth.kind, width=float(cloth.width_m),
                            height=float(cloth.height_m),
                            rotation_deg=float(cloth.rotation_deg),
                            shift=(float(cloth.shift_m[0]), float(cloth.shift_m[1])),
                            appearance_seed=int(cloth.appearance_seed))
    return settled_initial_state(spec, config, cache_dir)
