"""The default cloth physics backend: a PyBullet mass-spring soft body on a ground box.

Why it is built this way (measured on PyBullet 3.2.7, see docs/simulator.md and config.py):
- the deformable world (RESET_USE_DEFORMABLE_WORLD) with a mass-spring OBJ cloth; gravity
  is set before `loadSoftBody`; simulation-mesh vertex order equals OBJ vertex order, so
  mesh vertex indices (keypoints) index `positions()` directly;
- the ground is a thick box, not GEOM_PLANE: soft bodies float ~0.1 m above a plane shape,
  and a thin box lets a vertex pressed into it escape through its bottom face;
- a gripper is a collision-free kinematic body that grasped vertices are anchored to; in
  the "deng" style it holds the single vertex nearest the picker and goes up, across and
  down (Deng et al.'s picker), in the "arc" style it holds a patch and follows a
  half-ellipse arc, turning the patch over (config.py, trajectory.py);
- settling is adaptive (stop once the fastest vertex stays slow for a short window) and
  capped;
- every step is read back and guarded: PyBullet's self-collision response now and then
  throws one vertex 2 cm to 0.9 m in a single step while its springs are relaxed (a contact
  glitch, not a spring instability: it vanishes with self-collision off), or a whole patch
  with its stretched rim. Such a step is repaired (the thrown vertices put back,
  velocities zeroed) and counted in the report;
  more than `max_step_repairs` in one action, many vertices thrown at once (a real
  instability), or any other unphysical state raises
  SimulationDiverged (benchmarks/random_divergence.py, docs/simulator.md).

Episodes in one process are not bitwise reproducible in PyBullet (docs/simulator.md); run each
episode through `harness.sim.isolation` where determinism matters.
"""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path as FilePath

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from harness.camera import Camera
from harness.sim.config import SimConfig, get_preset
from harness.sim.errors import EmptyGraspError, SimulationDiverged
from harness.sim.mesh import ClothMesh
from harness.sim.protocol import (
    GripperMove,
    PickPlaceParams,
    PickPlaceReport,
    RenderedFrame,
    SimState,
)
from harness.sim.pybullet_render import (
    GROUND_RGBA,
    metric_depth,
    projection_matrix,
    view_matrix,
    write_texture,
)
from harness.sim.quiet_pybullet import pybullet as p
from harness.sim.trajectory import Path, half_ellipse_path, lift_move_lower_path

MAX_GRIPPERS = 2
_PARK = (0.0, 0.0, 5.0)  # where idle grippers wait (they have no collision shape)


class PyBulletClothSim:
    """ClothSim on PyBullet (DIRECT mode, TinyRenderer); one cloth per simulator."""

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = config if config is not None else get_preset("default")
        self._client = p.connect(p.DIRECT)
        self._tmp = tempfile.TemporaryDirectory(prefix="fold-harness-sim-")
        self._mesh: ClothMesh | None = None
        self._cloth: int | None = None
        self._edges = np.zeros((0, 2), dtype=np.int64)
        self._rest_lengths = np.zeros(0)
        self._last_x: np.ndarray | None = None  # positions after the last step (the guard's)
        self._repairs = 0  # glitch steps undone since the last reset_repairs()
        # The fastest vertex the guard let through as physical since the last action began
        # (m/s; 0 if none): how close kept motion came to `glitch_throw_speed`
        # (benchmarks/random_divergence.py prints it).
        self.fastest_kept_speed = 0.0
        self._build_world()

    # ------------------------------------------------------------------ world
    def _call(self, fn, *args, **kwargs):
        return fn(*args, physicsClientId=self._client, **kwargs)

    def _build_world(self) -> None:
        """Reset to an empty deformable world: ground box, gravity, timestep, grippers."""
        cfg = self.config
        self._call(p.resetSimulation, p.RESET_USE_DEFORMABLE_WORLD)
        self._call(p.setGravity, 0.0, 0.0, cfg.gravity)  # before loadSoftBody (docs/simulator.md)
        self._call(p.setTimeStep, cfg.timestep)
        half = [cfg.workspace_half_extent + 1.0] * 2 + [0.5 * cfg.ground_thickness]
        col = self._call(p.createCollisionShape, p.GEOM_BOX, halfExtents=half)
        vis = self._call(p.createVisualShape, p.GEOM_BOX, halfExtents=half,
                         rgbaColor=list(GROUND_RGBA))
        self._ground = self._call(p.createMultiBody, 0, col, vis, basePosition=[0, 0, -half[2]])
        self._call(p.changeDynamics, self._ground, -1, lateralFriction=cfg.ground_friction)
        self._grippers = [self._call(p.createMultiBody, 0, -1, -1, basePosition=list(_PARK))
                          for _ in range(MAX_GRIPPERS)]
        self._cloth = None

    def load_cloth(self, mesh: ClothMesh, appearance_seed: int = 0) -> None:
        """Create the cloth from `mesh`; the mesh as given is the springs' rest shape.

        A mesh lying lower than the collision margin is lifted to it (never more), so the
        cloth does not start inside the ground.
        """
        if self._cloth is not None:
            self._build_world()
        cfg = self.config
        lift = max(0.0, cfg.collision_margin - float(mesh.vertices[:, 2].min()))
        obj = mesh.with_vertices(mesh.vertices + np.array([0.0, 0.0, lift])).write_obj(
            FilePath(self._tmp.name) / "cloth.obj")
        self._cloth = self._call(
            p.loadSoftBody, str(obj), basePosition=[0, 0, 0], scale=1.0, mass=cfg.cloth_mass,
            useNeoHookean=0, useMassSpring=1, useBendingSprings=1,
            springElasticStiffness=cfg.spring_stiffness,
            springDampingStiffness=cfg.spring_damping, springDampingAllDirections=1,
            springBendingStiffness=cfg.spring_bending,
            useSelfCollision=int(cfg.self_collision), collisionMargin=cfg.collision_margin,
            frictionCoeff=cfg.friction, useFaceContact=int(cfg.face_contact),
            repulsionStiffness=cfg.repulsion)
        texture = write_texture(appearance_seed, FilePath(self._tmp.name))
        tex = self._call(p.loadTexture, str(texture))
        self._call(p.changeVisualShape, self._cloth, -1, textureUniqueId=tex,
                   rgbaColor=[1, 1, 1, 1])
        self._mesh = mesh
        self._last_x = None
        self._edges = mesh.edges()
        v = mesh.vertices
        self._rest_lengths = np.linalg.norm(v[self._edges[:, 0]] - v[self._edges[:, 1]], axis=1)
        n = self._raw_positions().shape[0]
        if n != mesh.num_vertices:
            raise RuntimeError(f"PyBullet built {n} vertices from a {mesh.num_vertices}-vertex "
                               "mesh (duplicate vertices in the OBJ?)")

    @property
    def mesh(self) -> ClothMesh:
        if self._mesh is None:
            raise RuntimeError("no cloth loaded; call load_cloth(mesh) first")
        return self._mesh

    # ------------------------------------------------------------ state reads
    def _raw_positions(self) -> np.ndarray:
        if self._cloth is None:
            raise RuntimeError("no cloth loaded; call load_cloth(mesh) first")
        _, verts = self._call(p.getMeshData, self._cloth, -1,
                              flags=p.MESH_DATA_SIMULATION_MESH)
        return np.asarray(verts, dtype=np.float64)

    def _check(self, x: np.ndarray, stretch: bool = True) -> None:
        """Raise SimulationDiverged when the state is no longer physical (`stretch=False`:
        the edge-stretch limit is the caller's, as in a move, where it means a slip)."""
        cfg = self.config
        if not np.all(np.isfinite(x)):
            bad = int(np.count_nonzero(~np.isfinite(x).all(axis=1)))
            raise SimulationDiverged("nan", f"{bad} of {len(x)} vertices are not finite")
        out = ((np.abs(x[:, :2]) > cfg.workspace_half_extent).any(axis=1)
               | (x[:, 2] < cfg.workspace_min_z) | (x[:, 2] > cfg.workspace_max_z))
        if out.any():
            i = int(np.argmax(out))
            raise SimulationDiverged(
                "workspace", f"{int(out.sum())} vertices outside the workspace, e.g. vertex "
                f"{i} at {np.round(x[i], 3).tolist()}")
        if stretch and len(self._edges):
            ratio = self._stretch(x)
            j = int(np.argmax(ratio))
            if ratio[j] > cfg.max_edge_stretch:
                raise SimulationDiverged(
                    "stretch", f"edge {self._edges[j].tolist()} stretched {ratio[j]:.1f}x its "
                    f"rest length (limit {cfg.max_edge_stretch})")

    def _neighbour_shift(self, step: np.ndarray, thrown: np.ndarray) -> np.ndarray:
        """Per vertex, the mean step of its mesh neighbours that were not thrown (0 if none)."""
        a, b = self._edges[:, 0], self._edges[:, 1]
        total = np.zeros_like(step)
        count = np.zeros(len(step))
        for src, dst in ((a, b), (b, a)):
            ok = ~thrown[src]
            np.add.at(total, dst[ok], step[src[ok]])
            np.add.at(count, dst[ok], 1.0)
        return total / np.maximum(count, 1.0)[:, None]

    def _vertex_stretch(self, x: np.ndarray) -> np.ndarray:
        """Per vertex, the largest stretch of its edges (1.0 for an edgeless vertex)."""
        out = np.ones(len(x))
        if len(self._edges):
            ratio = self._stretch(x)
            np.maximum.at(out, self._edges[:, 0], ratio)
            np.maximum.at(out, self._edges[:, 1], ratio)
        return out

    def _stretch(self, x: np.ndarray) -> np.ndarray:
        """Each edge's length over its rest length."""
        lengths = np.linalg.norm(x[self._edges[:, 0]] - x[self._edges[:, 1]], axis=1)
        return lengths / np.maximum(self._rest_lengths, 1e-9)

    def _max_stretch(self, x: np.ndarray) -> float:
        return float(self._stretch(x).max()) if len(self._edges) else 1.0

    def positions(self) -> np.ndarray:
        x = self._raw_positions()
        self._check(x)
        return x

    def save_state(self) -> SimState:
        """Positions only: PyBullet exposes no soft-body velocities, so save settled states."""
        return SimState(positions=self.positions(), extra={"kind": self.mesh.kind})

    def restore_state(self, state: SimState) -> None:
        """Put the cloth back at saved positions (velocities cannot be set; they are
        damped away by a short settle)."""
        x = np.asarray(state.positions, dtype=np.float64)
        if x.shape != (self.mesh.num_vertices, 3):
            raise ValueError(f"state has positions of shape {x.shape}; this cloth needs "
                             f"({self.mesh.num_vertices}, 3)")
        self._check(x)
        self._call(p.resetMeshData, self._cloth, vertices=x.tolist())
        self._last_x = None

    # --------------------------------------------------------------- stepping
    def _step(self, check_stretch: bool = True) -> np.ndarray:
        """One physics step, guarded against contact glitches; returns the new positions.

        A step in which a few vertices with relaxed springs (`glitch_max_stretch`) move
        faster than `max_vertex_speed` (4.8 m/s: 1 cm a step at dt 1/480, more than twice
        anything a 0.3 m/s gripper and gravity produce) is repaired: a thrown vertex goes
        back to where it was, moved by the mean step of its unthrown neighbours (pinning it
        there would stretch its springs when the glitch repeats); the others keep the step;
        every velocity is zeroed (PyBullet keeps node velocities through resetMeshData, so
        a thrown vertex would fly on). Undoing the whole step instead replays the same
        contact, which glitches again at once.
        """
        cfg = self.config
        before = self._last_x if self._last_x is not None else self._raw_positions()
        self._call(p.stepSimulation)
        x = self._raw_positions()
        if len(x) == len(before) and cfg.max_step_repairs > 0:
            limit = cfg.max_vertex_speed * cfg.timestep
            moved = np.linalg.norm(x - before, axis=1)
            with np.errstate(invalid="ignore"):
                thrown = ~(moved <= limit)
            if thrown.sum() > cfg.max_thrown_fraction * len(x):  # not a local glitch
                raise SimulationDiverged(
                    "speed", f"{int(thrown.sum())} of {len(x)} vertices moved faster than "
                    f"{cfg.max_vertex_speed} m/s in one step: the cloth is unstable")
            if thrown.any():  # the per-vertex stretch only when something moved too fast
                glitched = self._vertex_stretch(before) < cfg.glitch_max_stretch
                if cfg.glitch_throw_speed > 0:
                    glitched |= moved > cfg.glitch_throw_speed * cfg.timestep
                if cfg.glitch_spread:
                    glitched = spread_over(self._edges, thrown, glitched & thrown)
                kept = thrown & ~glitched
                if kept.any():
                    self.fastest_kept_speed = max(self.fastest_kept_speed,
                                                  float(moved[kept].max()) / cfg.timestep)
                thrown &= glitched
            if thrown.any():
                self._repairs += 1
                if self._repairs > cfg.max_step_repairs:
                    raise SimulationDiverged(
                        "glitch", f"{self._repairs} steps threw a vertex faster than "
                        f"{cfg.max_vertex_speed} m/s in one action (limit "
                        f"{cfg.max_step_repairs})")
                shift = self._neighbour_shift(x - before, thrown)
                x = np.where(thrown[:, None], before + shift, x)
                self._call(p.resetMeshData, self._cloth, vertices=x.tolist())
                self._call(p.resetBaseVelocity, self._cloth, [0, 0, 0], [0, 0, 0])
        self._check(x, stretch=check_stretch)
        self._last_x = x
        return x

    def _settle(self, max_seconds: float) -> tuple[int, bool]:
        """Step until the fastest vertex stays below `settle_speed` for a window."""
        cfg = self.config
        every = max(1, cfg.settle_check_steps)
        cap = int(np.ceil(max_seconds / cfg.timestep))
        window = max(1, int(np.ceil(cfg.settle_window_seconds / (every * cfg.timestep))))
        prev = self.positions()
        steps, quiet = 0, 0
        while steps < cap:
            for _ in range(every):
                x = self._step()
            steps += every
            speed = float(np.linalg.norm(x - prev, axis=1).max()) / (every * cfg.timestep)
            prev = x
            quiet = quiet + 1 if speed < cfg.settle_speed else 0
            if quiet >= window:
                return steps, True
        return steps, False

    def settle(self, max_seconds: float | None = None) -> int:
        cap = self.config.initial_settle_max_seconds if max_seconds is None else max_seconds
        steps, _ = self._settle(cap)
        return steps

    # ---------------------------------------------------------- pick & place
    def _grasp(self, x: np.ndarray, pick: np.ndarray, radius: float, taken: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """Vertices the picker at `pick` takes (none of `taken`), and where the gripper
        body starts (the vertices are anchored to it at their offsets)."""
        if self.config.pick_place_style == "deng":
            return self._grasp_nearest(x, pick, taken)
        return self._grasp_radius(x, pick, radius)

    def _grasp_nearest(self, x: np.ndarray, pick: np.ndarray, taken: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Deng et al.'s picker: the single vertex nearest the picker centre, within reach.

        The centre sits `picker_height` above the ground (their grasp height), or at the
        pick point where that is higher (a picker stops on a tall heap). The gripper body
        starts at the vertex itself, so the path drives that vertex.
        """
        cfg = self.config
        centre = np.array([pick[0], pick[1], max(cfg.picker_height, float(pick[2]))])
        d = np.linalg.norm(x - centre, axis=1)
        d[taken] = np.inf
        i = int(np.argmin(d))
        if not d[i] <= cfg.picker_reach:
            return np.zeros(0, dtype=np.int64), pick
        return np.array([i], dtype=np.int64), x[i].copy()

    def _grasp_radius(self, x: np.ndarray, pick: np.ndarray, radius: float
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The "arc" picker: every vertex within `radius` of its centre.

        The picker comes down from above and stops on the top surface under the pick point,
        then takes every vertex within `radius` (3-D) of its centre.
        """
        d_xy = np.linalg.norm(x[:, :2] - pick[:2], axis=1)
        under = np.flatnonzero(d_xy < radius)
        if len(under) == 0:
            return under.astype(np.int64), pick
        centre = np.array([pick[0], pick[1], x[under, 2].max()])
        taken = np.flatnonzero(np.linalg.norm(x - centre, axis=1) < radius)
        return taken.astype(np.int64), centre

    def _path(self, start: np.ndarray, target: np.ndarray, lift_height: float) -> Path:
        """The gripper path of the configured style from `start` to `target`."""
        cfg = self.config
        if cfg.pick_place_style == "deng":
            return lift_move_lower_path(start, target, lift_height)
        chord = float(np.linalg.norm(target[:2] - start[:2]))
        apex = max(lift_height, cfg.min_arc_height_ratio * chord)
        return half_ellipse_path(start, target, apex)

    def _place_height(self, x: np.ndarray, place: np.ndarray, exclude: np.ndarray,
                      radius: float) -> float:
        """Release height: above the place point's z and the cloth surface under it."""
        d_xy = np.linalg.norm(x[:, :2] - place[:2], axis=1)
        near = np.setdiff1d(np.flatnonzero(d_xy < radius), exclude)
        surface = x[near, 2].max() if len(near) else 0.0
        return max(float(place[2]), float(surface)) + self.config.place_clearance

    def pick_and_place(self, moves: list[GripperMove],
                       params: PickPlaceParams) -> PickPlaceReport:
        if not 1 <= len(moves) <= MAX_GRIPPERS:
            raise ValueError(f"pick_and_place takes 1 or {MAX_GRIPPERS} gripper moves, "
                             f"got {len(moves)}")
        cfg = self.config
        radius = params.grasp_radius if params.grasp_radius is not None else cfg.grasp_radius
        speed = params.speed if params.speed is not None else cfg.gripper_speed
        x = self.positions()
        self._repairs = 0
        self.fastest_kept_speed = 0.0
        grasps: list[np.ndarray] = []
        centres: list[np.ndarray] = []
        for move in moves:
            taken = np.concatenate(grasps) if grasps else np.zeros(0, dtype=np.int64)
            idx, centre = self._grasp(x, np.asarray(move.pick, dtype=np.float64), radius, taken)
            if len(idx) == 0 and params.require_grasp:
                nearest = float(np.linalg.norm(x[:, :2] - np.asarray(move.pick[:2]), axis=1).min())
                reach = cfg.picker_reach if cfg.pick_place_style == "deng" else radius
                raise EmptyGraspError(
                    f"pick point {tuple(round(c, 3) for c in move.pick)} grasped no vertex: the "
                    f"nearest is {nearest:.3f} m away (style {cfg.pick_place_style!r}, reach "
                    f"{reach:.3f} m)")
            grasps.append(idx)
            centres.append(centre)
        if len(grasps) == 2 and len(grasps[0]) and len(grasps[1]):
            grasps = _split_shared(x, grasps, centres)
        active = [i for i, g in enumerate(grasps) if len(g)]
        if not active:
            return PickPlaceReport(grasped_vertices=tuple(grasps), move_steps=0,
                                   settle_steps=0, settled=True)
        paths = []
        for i in active:
            place = np.asarray(moves[i].place, dtype=np.float64)
            z = self._place_height(x, place, grasps[i], radius)
            target = np.array([place[0], place[1], z])
            paths.append(self._path(centres[i], target, params.lift_height))
        carry = cfg.carry_speed_scale
        if carry == 1.0:  # every path at `speed`, the shorter ones slower to end together
            length = max(path.length for path in paths)
            n_steps = max(1, int(np.ceil(length / speed / cfg.timestep)))
        else:
            duration = max(path.duration(speed, carry) for path in paths)
            n_steps = max(1, int(np.ceil(duration / cfg.timestep)))

        def along(path: Path, s: int) -> float:
            """The arc-length fraction of `path` at step s of n_steps."""
            return s / n_steps if carry == 1.0 else path.fraction_at(s / n_steps, speed,
                                                                     carry)
        anchors = []
        slipped: int | None = None
        try:
            for slot, i in enumerate(active):
                body = self._grippers[slot]
                self._call(p.resetBasePositionAndOrientation, body, centres[i].tolist(),
                           [0, 0, 0, 1])
                anchors += [self._call(p.createSoftBodyAnchor, self._cloth, int(v), body, -1)
                            for v in grasps[i]]
            for s in range(1, n_steps + 1):
                for slot, path in enumerate(paths):
                    u = along(path, s)
                    turn = path.angle_at(u) if cfg.turn_grasp else 0.0
                    quat = p.getQuaternionFromAxisAngle(path.flip_axis.tolist(), turn)
                    self._call(p.resetBasePositionAndOrientation, self._grippers[slot],
                               path.at(u).tolist(), quat)
                # a held edge past slip_stretch slips out of the hand (released here), also
                # when one step took it past max_edge_stretch: settling then decides
                if self._max_stretch(self._step(check_stretch=False)) > cfg.slip_stretch:
                    slipped = s
                    break
            else:
                for _ in range(round(cfg.release_hold_seconds / cfg.timestep)):
                    self._step()
        finally:
            for a in anchors:
                self._call(p.removeConstraint, a)
            for body in self._grippers:
                self._call(p.resetBasePositionAndOrientation, body, list(_PARK), [0, 0, 0, 1])
        settle_steps, settled = self._settle(cfg.settle_max_seconds)
        return PickPlaceReport(grasped_vertices=tuple(grasps),
                               move_steps=n_steps if slipped is None else slipped,
                               settle_steps=settle_steps, settled=settled,
                               slipped=slipped is not None, repaired_steps=self._repairs)

    # -------------------------------------------------------------- rendering
    def render(self, camera: Camera) -> RenderedFrame:
        """RGB, metric depth and cloth mask from TinyRenderer, consistent with `camera`."""
        w, h, rgba, depth, seg = self._call(
            p.getCameraImage, camera.width, camera.height, viewMatrix=view_matrix(camera),
            projectionMatrix=projection_matrix(camera), renderer=p.ER_TINY_RENDERER,
            )
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)
        depth = metric_depth(np.asarray(depth).reshape(h, w), camera)
        seg = np.asarray(seg).reshape(h, w)
        mask = (seg & ((1 << 24) - 1)) == self._cloth if self._cloth is not None else seg < -1
        return RenderedFrame(rgb=np.ascontiguousarray(rgba[..., :3]), depth=depth,
                             mask=np.asarray(mask, dtype=bool))

    def close(self) -> None:
        if self._client is not None and self._client >= 0:
            with contextlib.suppress(p.error):
                p.disconnect(physicsClientId=self._client)
            self._client = -1
        self._tmp.cleanup()

    def __enter__(self) -> PyBulletClothSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _split_shared(x: np.ndarray, grasps: list[np.ndarray], centres: list[np.ndarray]
                  ) -> list[np.ndarray]:
    """A vertex within reach of both grippers goes to the nearer one (one anchor each)."""
    shared = np.intersect1d(grasps[0], grasps[1])
    if len(shared) == 0:
        return grasps
    d0 = np.linalg.norm(x[shared] - centres[0], axis=1)
    d1 = np.linalg.norm(x[shared] - centres[1], axis=1)
    to_second = shared[d1 < d0]
    to_first = shared[d1 >= d0]
    return [np.setdiff1d(grasps[0], to_second), np.setdiff1d(grasps[1], to_first)]


def spread_over(edges: np.ndarray, region: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The vertices of `region` joined to a seed by a path of mesh edges inside `region`.

    Why: a contact glitch can throw a whole patch at once (Trousers si seed 2 of `random`:
    68 vertices, one 5 m in a step); the stretched vertices at its rim move fast only
    because the thrown ones pull them, so they belong to the glitch too (config.py,
    `glitch_spread`).
    """
    n = len(region)
    inside = region[edges[:, 0]] & region[edges[:, 1]]
    a, b = edges[inside, 0], edges[inside, 1]
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return region & np.isin(labels, labels[seeds & region])
