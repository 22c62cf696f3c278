"""SoftGym <-> harness conventions: frames, camera parameters, pixels, depth and speeds.

The one place where SoftGym's conventions are translated (README, "Coming from
SoftGym"); every other module of `harness.compat.softgym` converts through these functions.

* Frames. SoftGym (FleX) is y-up with the cloth in the x-z plane; the harness is z-up with
  the cloth in the x-y plane. A FleX point (x, y, z) is the harness point (x, -z, y). Both
  frames are right-handed, so a rotation about the vertical axis keeps its sign, and a
  straight-down camera sees the same image: image right is +x in both, image down is FleX
  +z and harness -y.
* Particles. `pyflex.get_positions()` is a flat float32 array of N x 4 values
  (x, y, z, inverse mass), in particle order (row * dimx + col for a grid cloth).
* Units. Metres and seconds on both sides. SoftGym's picker speeds are metres per picker
  sub-step; the harness's task protocol scales them by `tasks.protocol_data.REFERENCE_SPEED`
  (0.005 m per sub-step = the simulator's default speed), and so does this module.
* Pixels. Both sides write a pixel as (u, v) = (column, row) from the top-left, and their
  `get_pixel_coord_from_world` projects exactly as `harness.camera.Camera.world_to_pixel`.
  Deng et al.'s `get_world_coord_from_pixel` reads the depth image transposed,
  `depth[round(u), round(v)]`; the harness reads `depth[v, u]` (harness/protocol/actions.py).
  `softgym_depth_at` reproduces theirs, `harness_depth_at` is ours.
* Depth files. Deng's datasets store depth as uint8 `depth * 255` (truncated): metres along
  the optical axis in steps of 1/255 m, the ground at 255 from a 1 m camera.
* Heights. FleX rests a cloth's particles one particle radius above the ground (about
  5 mm); ours rest at the collision margin (about 1.7 mm). A 1 m camera then sees our flat
  cloth at depth 0.9983 and the ground at 0.999998, which `depth * 255` maps to the same
  254, and Deng's agent mask `depth <= 0.996` (Policy/agent.py) finds no cloth. So what
  this layer reports (particle heights, depth, exported uint8 depth) is lifted by
  `FLEX_HEIGHT_LIFT` and its ground depth is exactly the camera height (`flex_depth`);
  positions coming in are lowered by as much. The harness's own observations are not.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from harness.camera import Camera
from harness.sim.config import SimConfig
from tasks.protocol_data import REFERENCE_SPEED

#: SoftGym's cloth particle radius, which is also its particle spacing (metres).
PARTICLE_RADIUS = 0.00625
#: The size SoftGym/FleX renders at before Deng et al. resize to `render_dim`.
RENDER_SIZE = 720
#: Name of the camera in SoftGym's `camera_params` dicts.
CAMERA_NAME = "default_camera"
#: A straight-down camera's Euler angles in SoftGym (x, y, z), radians.
DOWN_ANGLE = (0.0, -np.pi / 2.0, 0.0)

#: Where FleX rests a cloth's particles: one particle radius above the ground.
FLEX_REST_HEIGHT = PARTICLE_RADIUS
#: Where the harness rests them: the collision margin (2 mm in every preset, config.py).
HARNESS_REST_HEIGHT = SimConfig.collision_margin
#: Added to every height this layer reports, so a resting cloth sits where FleX's does.
FLEX_HEIGHT_LIFT = FLEX_REST_HEIGHT - HARNESS_REST_HEIGHT
_LIFT = np.array([0.0, 0.0, FLEX_HEIGHT_LIFT])

#: FleX (x, y, z) -> harness (x, -z, y), as a matrix acting on column vectors
FLEX_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def flex_to_world(points: np.ndarray) -> np.ndarray:
    """(..., 3) FleX y-up points -> harness z-up points (float64)."""
    return np.asarray(points, dtype=np.float64)[..., :3] @ FLEX_TO_WORLD.T


def world_to_flex(points: np.ndarray) -> np.ndarray:
    """(..., 3) harness z-up points -> FleX y-up points (float64)."""
    return np.asarray(points, dtype=np.float64)[..., :3] @ FLEX_TO_WORLD


def sim_to_flex(positions: np.ndarray) -> np.ndarray:
    """(..., 3) simulated harness positions -> the FleX positions this layer reports
    (frame converted, heights lifted by FLEX_HEIGHT_LIFT)."""
    return world_to_flex(np.asarray(positions, dtype=np.float64)[..., :3] + _LIFT)


def flex_to_sim(points: np.ndarray) -> np.ndarray:
    """(..., 3) reported FleX positions -> simulated harness positions (`sim_to_flex`'s
    inverse)."""
    return flex_to_world(points) - _LIFT


def particles_to_world(particle_pos: np.ndarray) -> np.ndarray:
    """pyflex's particle array (flat N*4 or (N, 4)) -> (N, 3) simulated harness positions."""
    flat = np.asarray(particle_pos, dtype=np.float64).ravel()
    if flat.size % 4:
        raise ValueError(f"particle_pos has {flat.size} values; pyflex lays particles out "
                         "as N x 4 (x, y, z, inverse mass)")
    return flex_to_sim(flat.reshape(-1, 4)[:, :3])


def world_to_particles(positions: np.ndarray, inverse_mass: float | np.ndarray) -> np.ndarray:
    """(N, 3) simulated harness positions -> pyflex's flat float32 array of N x 4 values."""
    x = np.asarray(positions, dtype=np.float64)
    out = np.empty((len(x), 4), dtype=np.float32)
    out[:, :3] = sim_to_flex(x)
    out[:, 3] = inverse_mass
    return out.ravel()


def vertical_rotation_deg(angle_deg: float) -> np.ndarray:
    """3x3 harness rotation about +z by `angle_deg`: what SoftGym's rotation about its
    vertical axis (`rotate_particles([0, angle, 0])`) is in our frame."""
    a = np.deg2rad(angle_deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ----------------------------------------------------------------------------- camera
def softgym_camera_params(camera: Camera, render_size: int = RENDER_SIZE) -> dict[str, Any]:
    """SoftGym's `camera_params` dict for the harness camera (straight down from above the
    origin), as `state["camera_params"]` and `env.camera_params` hold it."""
    return {CAMERA_NAME: {"pos": np.array([0.0, camera.eye_height, 0.0]),
                          "angle": np.array(DOWN_ANGLE), "width": render_size,
                          "height": render_size}}


def camera_from_params(camera_params: Mapping[str, Any], image_size: int,
                       fov_deg: float = 45.0) -> Camera:
    """The harness camera of SoftGym `camera_params` rendering `image_size` pixels square.

    Only a camera straight down from above the origin has a harness counterpart (Deng et
    al.'s and Foldsformer's); anything else raises a one-line ValueError.
    """
    params = camera_params.get(CAMERA_NAME, camera_params)
    try:
        pos = np.asarray(params["pos"], dtype=np.float64)
        angle = np.asarray(params["angle"], dtype=np.float64)
    except (KeyError, TypeError):
        raise ValueError(f"camera_params {camera_params!r} has no {CAMERA_NAME!r} with 'pos' "
                         "and 'angle'") from None
    if pos.shape != (3,) or abs(pos[0]) > 1e-6 or abs(pos[2]) > 1e-6 or pos[1] <= 0:
        raise ValueError(f"camera position {pos.tolist()} is not supported; valid: "
                         "[0, h, 0] with h > 0 (straight above the origin)")
    if angle.shape != (3,) or not np.allclose(angle, DOWN_ANGLE, atol=1e-6):
        raise ValueError(f"camera angle {angle.tolist()} is not supported; valid: "
                         f"{list(DOWN_ANGLE)} (looking straight down)")
    return Camera(width=image_size, height=image_size, fov_deg=fov_deg,
                  eye_height=float(pos[1]))


def scene_camera(camera_params: Mapping[str, Any], image_size: int) -> Camera:
    """The camera a scene renders with for the `camera_params` of a cached state: theirs
    where it looks straight down from above the origin, else the harness's straight-down
    camera, with a warning. A camera does not change a cloth's state, so SoftGym's own
    ClothFold states (their camera at (0, 0.82, 0.82), 45 degrees down; softgym/envs/
    cloth_env.py, `get_default_config`) load as the cloths they hold."""
    try:
        return camera_from_params(camera_params, image_size)
    except ValueError as error:
        camera = Camera(width=image_size, height=image_size)
        warnings.warn(f"{error}; rendering straight down from {camera.eye_height} m above the "
                      "origin instead (the cloth's state does not depend on the camera)",
                      stacklevel=3)
        return camera


# ----------------------------------------------------------------------------- pixels
def softgym_pixel_from_world(point: np.ndarray, camera: Camera) -> np.ndarray:
    """(u, v) of a FleX point: what Deng et al.'s `get_pixel_coord_from_world` returns."""
    return camera.world_to_pixel(flex_to_world(point))


def softgym_depth_at(depth: np.ndarray, pixel: np.ndarray) -> float:
    """Deng et al.'s depth reading at `pixel`: `depth[round(u), round(v)]` (transposed),
    clamped into the image (theirs raises IndexError at the border)."""
    h, w = depth.shape
    u = int(np.clip(np.rint(pixel[0]), 0, h - 1))
    v = int(np.clip(np.rint(pixel[1]), 0, w - 1))
    return float(depth[u, v])


def harness_depth_at(depth: np.ndarray, pixel: np.ndarray) -> float:
    """The harness's depth reading at `pixel`: `depth[v, u]`, as harness/protocol/actions.py
    reads."""
    h, w = depth.shape
    u = int(np.clip(pixel[0], 0, w - 1e-6))
    v = int(np.clip(pixel[1], 0, h - 1e-6))
    return float(depth[v, u])


def softgym_world_from_pixel(pixel: np.ndarray, depth: np.ndarray, camera: Camera,
                             transposed: bool = True) -> np.ndarray:
    """The FleX point seen at `pixel`: Deng et al.'s `get_world_coord_from_pixel`.

    `transposed=True` reads the depth as they do (`softgym_depth_at`), so a ported script
    computes what it computed on SoftGym; `transposed=False` reads it as the harness does.
    """
    uv = np.asarray(pixel, dtype=np.float64)[:2]
    d = softgym_depth_at(depth, uv) if transposed else harness_depth_at(depth, uv)
    return world_to_flex(camera.pixel_to_world(uv, d))


# ------------------------------------------------------------------------------ depth
def flex_depth(depth: np.ndarray, mask: np.ndarray, eye_height: float) -> np.ndarray:
    """Our metric depth as this layer reports it: the cloth (`mask`) FLEX_HEIGHT_LIFT
    nearer, everything else at exactly `eye_height` (the ground seen straight down), so
    that `depth <= 0.996` and `depth * 255` separate a flat cloth as on FleX."""
    d = np.asarray(depth, dtype=np.float32)
    lifted = np.maximum(d - np.float32(FLEX_HEIGHT_LIFT), np.float32(0.0))
    return np.where(np.asarray(mask, dtype=bool), lifted, np.float32(eye_height)
                    ).astype(np.float32)


def depth_to_uint8(depth: np.ndarray) -> np.ndarray:
    """Metric depth -> Deng's uint8 file depth (`(depth * 255).astype(uint8)`, clipped to
    0..255 first where theirs would wrap around)."""
    return np.clip(np.asarray(depth, dtype=np.float64) * 255.0, 0.0, 255.0).astype(np.uint8)


def depth_from_uint8(depth: np.ndarray) -> np.ndarray:
    """Deng's uint8 file depth -> metric depth (float32 metres, 1/255 m steps)."""
    return (np.asarray(depth, dtype=np.float32) / np.float32(255.0)).astype(np.float32)


def mask_from_uint8_depth(depth: np.ndarray) -> np.ndarray:
    """Cloth pixels of a uint8 depth image as Deng's dataset loader finds them: every
    pixel nearer than the farthest one (the ground)."""
    d = np.asarray(depth)
    return d < d.max()


# ----------------------------------------------------------------------------- speeds
def speed_scale(softgym_speed: float) -> float:
    """A SoftGym picker speed (metres per sub-step) relative to the harness default, as
    the task protocol converts Deng's speeds (tasks/protocol_data.py)."""
    if not softgym_speed > 0:
        raise ValueError(f"picker speed {softgym_speed!r} must be > 0 (metres per sub-step)")
    return float(softgym_speed) / REFERENCE_SPEED
