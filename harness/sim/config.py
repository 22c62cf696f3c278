"""Typed configuration of the PyBullet cloth simulator, with named presets.

Why these numbers: PyBullet's deformable world integrates springs explicitly (only
damping is implicit), so stiffness is bounded by the timestep (roughly
k * dt^2 / m_node <= 3.5 with self-collision on); self-collision needs
2 * collision_margin < edge length; and PyBullet's cloth friction acts weaker than the
coefficient given (2.0 behaves like mu 0.6-1.0). See docs/simulator.md.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

#: Gripper styles of `SimConfig.pick_place_style` (see the field's comment).
PICK_PLACE_STYLES = ("arc", "deng")

#: The simulator's behaviour revision. The fields of a SimConfig name the physics; this
#: number names the code that computes it (harness/sim: the backend and its step guard,
#: settling, meshes and garments, rendering). Bump it in the change that makes that code
#: compute other bytes for the same SimConfig: it is part of `SimConfig.key()`, so every
#: cache (initial states, oracle references, demonstrations) and every run.json made
#: before is keyed apart. tests/golden/ pins the bytes of the current revision
#: (docs/simulator.md, "Changing behaviour").
SIM_BEHAVIOUR_REVISION = 2
#: The revision whose keys carry no revision entry: the simulator that the presets' keys of
#: December 17, 2026 were made with (default 8e885a4f, tiny d140a992), which has computed
#: the same bytes since, so the caches made under those keys stay valid.
FIRST_SIM_REVISION = 1


@dataclass(frozen=True)
class SimConfig:
    """Everything that changes what the cloth simulation computes.

    Two runs with equal configs (and equal meshes, seeds and actions) give bitwise-equal
    positions in fresh processes; `key()` is a stable identity for caches.
    """

    # integration
    # 1/480, not 1/360: at 1/360 single-vertex drags of the `random` policy blew the cloth up
    # (one vertex jumps 0.1-0.2 m in a step) in 4 of 20 Corner episodes; 1/480 costs ~33 %
    # more per action (benchmarks/random_divergence.py)
    timestep: float = 1.0 / 480.0
    gravity: float = -9.81
    # cloth material (mass-spring model; the OBJ rest shape defines spring rest lengths)
    cloth_mass: float = 0.5  # kg for the whole cloth
    spring_stiffness: float = 100.0
    spring_damping: float = 0.1
    spring_bending: float = 0.5
    self_collision: bool = True
    collision_margin: float = 0.002  # metres; must stay below half an edge length
    repulsion: float = 0.5
    friction: float = 2.0
    ground_friction: float = 1.0
    # PyBullet's face contact (useFaceContact): contacts against the cloth's triangles, not
    # only its vertices. True: as before the field existed.
    face_contact: bool = True
    # The ground box's thickness (its top face is z = 0). A vertex pressed deeper than half
    # of it is pushed out through the bottom face and falls away: at 0.1 m a random drag
    # sent vertices to z = -0.11 (benchmarks/random_divergence.py).
    ground_thickness: float = 1.0
    # mesh resolution: vertices along the longer side, passed to make_cloth_mesh
    vertices_per_side: int = 17
    # gripper. pick_place_style "deng": Deng et al.'s picker (the single vertex nearest the
    # picker centre within `picker_reach`; straight up, across at height, straight down; no
    # turn). "arc": every vertex within `grasp_radius`, a half-ellipse path, the patch turned
    # over along it. See trajectory.py and benchmarks/pick_place_style.py for why and how well.
    pick_place_style: str = "deng"
    picker_reach: float = 0.06125  # metres from the picker centre (Deng: sphere 0.05 + 0.005
    # threshold + particle radius 0.00625)
    picker_height: float = 0.05  # metres: the picker centre's height when it grasps (Deng's
    # grasp height, its sphere radius), or the surface under the pick where that is higher
    grasp_radius: float = 0.03  # "arc": metres around the pick point (takes >= 3 vertices)
    gripper_speed: float = 0.3  # metres per second along the path (PickPlaceParams.speed None)
    # "deng": the across part of the path, at the lift height, moves this many times faster
    # than the lift and the lowering. 1.0: one speed throughout, as before the field existed.
    carry_speed_scale: float = 1.0
    # the arc peaks at max(lift_height, ratio * pick-to-place distance): a flat arc over a
    # long fold (triangle: 0.42 m under 0.1 m of lift) drags the cloth instead of folding it
    min_arc_height_ratio: float = 0.5
    turn_grasp: bool = True  # turn the grasped patch over along the arc (see trajectory.py)
    # The grasp slips (the gripper lets go where it is) once an edge is stretched this much
    # during the move. A single held vertex dragging a heap pinned by friction stretched
    # springs steadily past the divergence limit (`random` policy, Corner); Deng's picker
    # likewise refuses moves that would over-stretch the cloth (its `spring_coef`). Just
    # below max_edge_stretch: at 3.0 two Trousers leg-over-leg oracle steps slipped; at 3.75
    # none did (benchmarks/pick_place_style.py).
    slip_stretch: float = 3.75
    place_clearance: float = 0.01  # metres above the surface under the place point at release
    release_hold_seconds: float = 0.0  # hold still at the place point before release
    # adaptive settling: stop when the max vertex speed stays below threshold for a window
    settle_speed: float = 0.05  # m/s
    settle_window_seconds: float = 0.05
    settle_check_steps: int = 8  # read positions every this many steps
    settle_max_seconds: float = 1.0  # cap after a pick-and-place
    initial_settle_max_seconds: float = 2.0  # cap for the first settle after load_cloth
    # divergence detection, after every step and on every read. A step that moves a few
    # vertices faster than max_vertex_speed is a self-collision contact glitch and is
    # repaired (pybullet_backend.py `_step`); more than max_step_repairs of them in one
    # action raise SimulationDiverged ("glitch"), and more than max_thrown_fraction of the
    # vertices at once is a real instability ("speed"); max_step_repairs 0 turns the guard
    # off. Without it `random` diverged in 19 of 250 episodes (benchmarks/
    # random_divergence.py, results/README.md).
    max_vertex_speed: float = 4.8  # m/s (1 cm a step at dt 1/480)
    max_thrown_fraction: float = 0.5
    max_step_repairs: int = 400
    # Only vertices whose edges are all below this stretch count as glitched: a stretched
    # vertex moving fast may be a slip's recoil, which is physical (docs/simulator.md).
    glitch_max_stretch: float = 1.5
    # A vertex faster than this (m/s) is a glitch whatever its stretch: no recoil moves a
    # vertex 10 cm in one step (48 m/s at dt 1/480; the fastest vertex kept in 250 clean
    # `random` episodes moved 19.2 m/s, benchmarks/random_divergence.py). 0 turns the
    # rule off, as before it existed (docs/simulator.md, "Contact glitches and the step
    # guard").
    glitch_throw_speed: float = 48.0
    # Fast vertices joined by mesh edges to a glitched one are glitched too: the stretched
    # rim of a thrown patch moves fast only because the patch pulls it. False: as before
    # it existed.
    glitch_spread: bool = True
    max_edge_stretch: float = 4.0  # edge length / rest length
    workspace_half_extent: float = 1.5  # |x|, |y| bound in metres
    workspace_min_z: float = -0.05
    workspace_max_z: float = 1.5

    def __post_init__(self) -> None:
        if self.pick_place_style not in PICK_PLACE_STYLES:
            raise ValueError(f"unknown pick_place_style {self.pick_place_style!r}; valid "
                             "styles: " + ", ".join(PICK_PLACE_STYLES))

    def key(self) -> dict:
        """Plain-dict form for hashing into cache keys and writing into records.

        Fields added after caches were first written leave the key while they hold the
        value that reproduces the physics from before them (KEY_NEUTRAL_DEFAULTS), so those
        caches stay valid; any other value changes the key. So does a revision of the
        simulator's code past FIRST_SIM_REVISION (`sim_revision`).
        """
        key = asdict(self)
        for name, neutral in KEY_NEUTRAL_DEFAULTS.items():
            if key[name] == neutral:
                del key[name]
        if SIM_BEHAVIOUR_REVISION != FIRST_SIM_REVISION:
            key["sim_revision"] = SIM_BEHAVIOUR_REVISION
        return key

    def replace(self, **changes: object) -> SimConfig:
        """A copy with some fields changed (unknown names raise a one-line ValueError)."""
        valid = {f.name for f in fields(self)}
        bad = sorted(set(changes) - valid)
        if bad:
            raise ValueError(f"unknown SimConfig field {bad[0]!r}; valid fields: "
                             + ", ".join(sorted(valid)))
        return replace(self, **changes)  # type: ignore[arg-type]


# Fields left out of SimConfig.key() at these values: each is the behaviour the simulator
# had before the field existed (glitch_max_stretch was a constant of pybullet_backend.py),
# so a config at these values has the key it had then. Add a field here only with such a
# value. The defaults of glitch_throw_speed and glitch_spread are not neutral: they changed
# both presets' keys on purpose (docs/simulator.md, "Cache keys of later fields"). A change
# of the code, not of a field, bumps SIM_BEHAVIOUR_REVISION instead: the backend constant
# that became glitch_max_stretch had entered without one (docs/simulator.md, "Changing
# behaviour").
KEY_NEUTRAL_DEFAULTS: dict[str, object] = {"glitch_max_stretch": 1.5, "glitch_throw_speed": 0.0,
                                           "glitch_spread": False, "face_contact": True,
                                           "carry_speed_scale": 1.0}


PRESETS: dict[str, SimConfig] = {
    # The documented default: 17 vertices along the longer side (289 on a square), dt 1/480,
    # the prototypes' stable material (k 100, damping 0.1, bending 0.5, margin 2 mm,
    # repulsion 0.5, friction 2.0), Deng's single-vertex picker (up, across, down) at
    # 0.3 m/s, a 1 m thick ground; ~3-6 s per pick-and-place on one core
    # (benchmarks/sim_speed.py, benchmarks/pick_place_style.py).
    "default": SimConfig(),
    # Coarse and fast, for tests and CPU smoke runs: 9 x 9 vertices.
    "tiny": SimConfig(vertices_per_side=9, grasp_radius=0.04, settle_max_seconds=0.6,
                      initial_settle_max_seconds=1.0),
}


def parse_field_override(text: str) -> tuple[str, float | int | bool | str]:
    """`FIELD=VALUE` for a SimConfig field (a number, true/false or text), as the
    benchmarks' `--set` takes it; a bad one raises a one-line ValueError naming the valid
    fields (a bad text value is refused by SimConfig itself)."""
    name, sep, value = text.partition("=")
    defaults = SimConfig().__dict__
    if not sep or name not in defaults:
        raise ValueError(f"--set {text!r}: expected FIELD=VALUE with a SimConfig field: "
                         + ", ".join(sorted(defaults)))
    if isinstance(defaults[name], str):
        return name, value
    if isinstance(defaults[name], bool):
        if value.lower() not in ("true", "false", "1", "0"):
            raise ValueError(f"--set {text!r}: {name} is true or false")
        return name, value.lower() in ("true", "1")
    try:
        return name, type(defaults[name])(value)
    except ValueError:
        raise ValueError(f"--set {text!r}: {value!r} is not a number") from None


def get_preset(name: str) -> SimConfig:
    """The named preset; a bad name raises a one-line ValueError naming the choices."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown sim preset {name!r}; valid presets: "
                         + ", ".join(sorted(PRESETS))) from None
