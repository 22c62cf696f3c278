"""The part of pyflex that scripts built on SoftGym call, on the harness simulator.

`from harness.compat.softgym import pyflex` in place of `import pyflex`: the functions act
on the scene made active last (scene.py), as pyflex acts on its one scene. Positions are
FleX's layout and frame (flat N x 4: x, y, z, inverse mass; y-up). What pyflex does and this
module cannot (scenes, shapes, phases, fluids) raises a one-line NotImplementedError.
"""

from __future__ import annotations

import numpy as np

from harness.compat.softgym.conversions import RENDER_SIZE
from harness.compat.softgym.scene import active_scene, set_default_preset

#: Depth of the pixels where `render_cloth` sees no cloth (metres, beyond any scene).
EMPTY_DEPTH = 10.0


def init(*args: object, sim_preset: str | None = None, **kwargs: object) -> None:
    """No window or GPU context to make; `sim_preset` (not pyflex's) names the harness
    preset of the scenes that flex_utils.set_square_scene makes."""
    if sim_preset is not None:
        set_default_preset(sim_preset)


def get_positions() -> np.ndarray:
    return active_scene().particle_pos()


def set_positions(positions: np.ndarray) -> None:
    active_scene().set_particle_pos(positions)


def get_velocities() -> np.ndarray:
    return active_scene().velocities()


def set_velocities(velocities: np.ndarray) -> None:
    """Accepted and dropped: PyBullet cannot set soft-body velocities (a step damps them)."""


def get_n_particles() -> int:
    return active_scene().mesh.num_vertices


def step(*args: object) -> None:
    active_scene().step()


def render() -> tuple[np.ndarray, np.ndarray]:
    """(rgba, depth) flat at 720 x 720, rows bottom-up, as pyflex.render() returns them
    (Deng's render_image reshapes and flips them back)."""
    frame = active_scene().render(RENDER_SIZE)
    rgba = np.concatenate([frame.rgb, np.full((*frame.depth.shape, 1), 255, np.uint8)],
                          axis=2)
    return rgba[::-1].ravel(), frame.depth[::-1].astype(np.float32).ravel()


def render_cloth() -> tuple[np.ndarray, np.ndarray]:
    """`render()` of the cloth alone: elsewhere RGBA 0 and depth EMPTY_DEPTH, which their
    scripts clear with `depth[depth > 5] = 0` (SoftGym's examples)."""
    frame = active_scene().render(RENDER_SIZE)
    rgba = np.concatenate([frame.rgb, np.full((*frame.depth.shape, 1), 255, np.uint8)],
                          axis=2)
    rgba[~frame.mask] = 0
    depth = np.where(frame.mask, frame.depth, np.float32(EMPTY_DEPTH)).astype(np.float32)
    return rgba[::-1].ravel(), depth[::-1].ravel()


def _unsupported(name: str):
    def fn(*args: object, **kwargs: object) -> None:
        raise NotImplementedError(f"pyflex.{name} is not supported on the harness simulator "
                                  "(docs/softgym.md)")
    fn.__name__ = name
    return fn


set_scene = _unsupported("set_scene")
get_shape_states = _unsupported("get_shape_states")
set_shape_states = _unsupported("set_shape_states")
get_phases = _unsupported("get_phases")
set_phases = _unsupported("set_phases")
add_sphere = _unsupported("add_sphere")
add_box = _unsupported("add_box")
set_camera_params = _unsupported("set_camera_params")
