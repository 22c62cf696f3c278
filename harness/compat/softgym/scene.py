"""One cloth scene on the harness simulator, seen the way pyflex shows a scene.

pyflex is a process-wide singleton (one scene, module functions); `ClothEnv`, the gym-style
env and the `pyflex` shim of this package all act on a `Scene`, and the shim on the scene
made active last (`activate`), as pyflex acts on the scene set last.

Positions go in and out in FleX's y-up frame through `conversions`; the simulation is the
harness's own (`PyBulletClothSim`), so what it computes is PyBullet's, not FleX's. Heights
and depth go out where FleX's resting cloth would be (conversions.py, "Heights").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harness.camera import Camera
from harness.compat.softgym.cached_states import SoftGymStart, start_positions
from harness.compat.softgym.conversions import (
    PARTICLE_RADIUS,
    flex_depth,
    flex_to_sim,
    particles_to_world,
    scene_camera,
    sim_to_flex,
    softgym_camera_params,
    world_to_flex,
    world_to_particles,
)
from harness.sim.config import get_preset
from harness.sim.mesh import ClothMesh
from harness.sim.protocol import (
    GripperMove,
    PickPlaceParams,
    PickPlaceReport,
    RenderedFrame,
    SimState,
)
from harness.sim.pybullet_backend import PyBulletClothSim

#: Seconds one `step()` advances: FleX's step in SoftGym's cloth scenes (dt = 0.01 s).
FLEX_STEP_SECONDS = 0.01

_ACTIVE: list[Scene] = []
#: The sim preset of scenes made without an env (flex_utils.set_square_scene); pyflex.init
#: sets it.
_STANDALONE_PRESET = ["default"]


def default_preset() -> str:
    return _STANDALONE_PRESET[0]


def set_default_preset(name: str) -> None:
    get_preset(name)  # a one-line ValueError naming the presets for an unknown name
    _STANDALONE_PRESET[0] = name


def active_scene() -> Scene:
    """The scene made active last (what the `pyflex` shim acts on)."""
    if not _ACTIVE:
        raise RuntimeError("no SoftGym scene yet: create a ClothEnv (or a SoftGym env) and "
                           "reset it first")
    return _ACTIVE[-1]


class Scene:
    """A flat cloth from a SoftGym (config, state), simulated by the harness."""

    def __init__(self, sim_preset: str = "default", image_size: int = 224) -> None:
        self.sim_config = get_preset(sim_preset)
        self.image_size = image_size
        self.camera = Camera(width=image_size, height=image_size)
        self._sim: PyBulletClothSim | None = None
        self._mesh: ClothMesh | None = None
        self._velocity = np.zeros((0, 3))
        self.config: dict[str, Any] = {}

    # ------------------------------------------------------------------- loading
    def load(self, start: SoftGymStart) -> None:
        """Build the start's cloth flat at its rest shape, put it at the state's particle
        positions (resampled, cached_states.py) and settle it; make this scene active."""
        camera_params = start.state.get("camera_params") or start.config.get("camera_params")
        if camera_params is not None:
            self.camera = scene_camera(camera_params, self.image_size)
        mesh, positions = start_positions(start, self.sim_config)
        self.close()
        self._sim = PyBulletClothSim(self.sim_config)
        self._sim.load_cloth(mesh)
        self._sim.restore_state(SimState(positions=positions))
        self._sim.settle()
        self._mesh = mesh
        self._velocity = np.zeros((mesh.num_vertices, 3))
        ny, nx = mesh.metadata["grid_shape"]
        self.config = {**dict(start.config), "ClothSize": [nx, ny],
                       "source_ClothSize": list(start.config["ClothSize"]),
                       "camera_name": "default_camera",
                       "camera_params": softgym_camera_params(self.camera)}
        self.activate()

    def activate(self) -> None:
        if self in _ACTIVE:
            _ACTIVE.remove(self)
        _ACTIVE.append(self)

    @property
    def sim(self) -> PyBulletClothSim:
        if self._sim is None:
            raise RuntimeError("the scene has no cloth yet; call reset(config, state) first")
        return self._sim

    @property
    def mesh(self) -> ClothMesh:
        if self._mesh is None:
            raise RuntimeError("the scene has no cloth yet; call reset(config, state) first")
        return self._mesh

    @property
    def camera_params(self) -> dict[str, Any]:
        return softgym_camera_params(self.camera)

    # -------------------------------------------------------------- pyflex's view
    @property
    def inverse_mass(self) -> float:
        return self.mesh.num_vertices / self.sim_config.cloth_mass

    def flex_positions(self) -> np.ndarray:
        """(N, 3) float64 particle positions in FleX's frame, at FleX's heights."""
        return sim_to_flex(self.sim.positions())

    def particle_pos(self) -> np.ndarray:
        """pyflex.get_positions(): flat float32, N x (x, y, z, inverse mass), FleX frame."""
        return world_to_particles(self.sim.positions(), self.inverse_mass)

    def set_particle_pos(self, particle_pos: np.ndarray) -> None:
        """pyflex.set_positions(): the cloth put at the given particles (a vertex below
        the ground is lifted to the collision margin: PyBullet would shoot it out)."""
        x = particles_to_world(particle_pos)
        if len(x) != self.mesh.num_vertices:
            raise ValueError(f"{len(x)} particles given; this cloth has "
                             f"{self.mesh.num_vertices}")
        x[:, 2] = np.maximum(x[:, 2], self.sim_config.collision_margin)
        self.sim.restore_state(SimState(positions=x))
        self._velocity = np.zeros_like(x)

    def velocities(self) -> np.ndarray:
        """pyflex.get_velocities(): flat float32 N x 3, FleX frame, measured over the last
        step() (PyBullet exposes no soft-body velocities)."""
        return world_to_flex(self._velocity).astype(np.float32).ravel()

    def step(self) -> None:
        """pyflex.step(): about FLEX_STEP_SECONDS of physics."""
        before = self.sim.positions()
        steps = self.sim.settle(max_seconds=FLEX_STEP_SECONDS)
        self._velocity = (self.sim.positions() - before) / max(
            steps * self.sim_config.timestep, 1e-9)

    def render(self, size: int | None = None, height: int | None = None) -> RenderedFrame:
        """The frame at `size` (square, or `size` x `height`) with FleX's depth: the cloth
        at FleX's height, the ground at exactly the camera height (`flex_depth`)."""
        w = self.image_size if size is None else int(size)
        h = w if height is None else int(height)
        frame = self.sim.render(Camera(width=w, height=h, fov_deg=self.camera.fov_deg,
                                       eye_height=self.camera.eye_height))
        return RenderedFrame(rgb=frame.rgb, mask=frame.mask,
                             depth=flex_depth(frame.depth, frame.mask, self.camera.eye_height))

    def pick_and_place(self, moves_flex: list[tuple[np.ndarray, np.ndarray]],
                       params: PickPlaceParams) -> PickPlaceReport:
        """Our primitive with pick/place points given in FleX coordinates."""
        moves = [GripperMove(pick=tuple(map(float, flex_to_sim(a))),
                             place=tuple(map(float, flex_to_sim(b))))
                 for a, b in moves_flex]
        report = self.sim.pick_and_place(moves, params)
        self._velocity = np.zeros((self.mesh.num_vertices, 3))
        return report

    def grid_keypoints(self) -> list[int]:
        """The 3x3 keypoint particle indices, row*3+col (Deng's get_square_keypoints_idx)."""
        return [int(i) for i in self.mesh.keypoints]

    def particle_radius(self) -> float:
        """The simulated grid's spacing (SoftGym's particle radius is its spacing)."""
        return float(self.mesh.metadata.get("spacing", PARTICLE_RADIUS))

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
            self._sim = None
        if self in _ACTIVE:
            _ACTIVE.remove(self)
