"""The released BiFold bimanual dataset as a harness demonstration dataset.

One episode per official sequence (one VR recording of one garment, `layout.frame_sequence`),
its steps the sequence's actions in time order (the frame each is observed at), from both
partition CSVs: the rows of the imported partition are demonstration steps, the other
partition's rows are kept as context steps (`DemoStep.training` False), as the official
`context` column lists every earlier action of the sequence whatever its partition
(`create_dataset_partitions.create_context`). A sequence with no row in the imported
partition is left out.

Per step and arm, as the official loader makes its labels (`BimanualDataset.__getitem__`):
the pick is the grasped vertices (`*_grip_from`) on the mesh of the step's frame, the place
the released vertices (`*_grip_to`) on the mesh of the arm's end frame, both through the
sequence's camera matrix (`layout.project`). The official target is a Gaussian per vertex
(processor `strategy: gmm`); ours is one pixel per arm, the vertices' mean. The official
target peaks at pixel round(u) (pixel centres on integers) and ours at floor(u) (centres at
+0.5, harness/camera.py), so half a pixel is added: the same pixel is taught. World points
and vertices are the recording's, turned z-up (`layout.Y_UP_TO_Z_UP`).

The harness camera looks straight down (harness/camera.py); the renders' camera looks from
45-90 degrees of elevation (render_view_blenderproc.py), which it cannot describe. Each
episode's camera record keeps the image size and the vertical field of view of K and puts
the eye at the cloth centre's distance along the optical axis, and the episode's `cloth`
record keeps the official K and camera matrix (docs/bimanual.md, "Training on the BiFold
dataset", says what this means for each method).
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from tqdm import tqdm

from harness.camera import Camera
from harness.compat.bifold.layout import (
    ARM_NAMES,
    DEPTH_SCALE,
    PARTITIONS,
    Y_UP_TO_Z_UP,
    BiFoldFormatError,
    Meshes,
    OfficialAction,
    Renders,
    actions_dir,
    frame_category,
    frame_index,
    frame_sequence,
    project,
    read_actions,
    require_dir,
)
from harness.data import DatasetWriter, DemoEpisode, DemoStep, software_versions
from harness.util.progress import progress_enabled

SOURCE = "bifold"  # the `cloth["source"]` and parameters' `source` of imported episodes
PIXEL_CENTRE = 0.5  # official pixel c is our pixel c + 0.5 (module docstring)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_sequences(root: Path, partition: str, actions: str | None
                   ) -> tuple[dict[str, list[OfficialAction]], dict[str, str], str]:
    """{sequence: its actions in time order} of the sequences with a row in `partition`,
    the CSVs' digests, and the actions directory's name."""
    if partition not in PARTITIONS:
        raise BiFoldFormatError(f"unknown partition {partition!r}; valid: "
                                f"{', '.join(PARTITIONS)}")
    directory = actions_dir(root, actions)
    wanted = directory / f"{partition}.csv"
    if not wanted.is_file():
        raise BiFoldFormatError(f"{wanted} does not exist; expected the official "
                                f"{partition} partition of actions")
    rows: list[OfficialAction] = []
    digests = {}
    for name in PARTITIONS:  # the other partition, when present, gives context steps
        path = directory / f"{name}.csv"
        if path.is_file():
            rows += read_actions(path, name)
            digests[f"{directory.name}/{path.name}"] = _digest(path)
    by_sequence: dict[str, list[OfficialAction]] = {}
    for action in rows:
        by_sequence.setdefault(frame_sequence(action.frame), []).append(action)
    order = {name: i for i, name in enumerate(PARTITIONS)}
    sequences = {}
    for sequence in sorted(by_sequence):
        steps = sorted(by_sequence[sequence],
                       key=lambda a: (frame_index(a.frame), order[a.partition], a.row))
        if any(a.partition == partition for a in steps):
            sequences[sequence] = steps
    return sequences, digests, directory.name


def _arm_pixels(camera_matrix: np.ndarray, vertices: np.ndarray, ids: Iterable[int],
                shape: tuple[int, int], where: str) -> tuple[np.ndarray, np.ndarray]:
    """(pixel (u, v) in the harness convention, world point z-up) of vertices `ids`."""
    ids = list(ids)
    if max(ids) >= len(vertices):
        raise BiFoldFormatError(f"{where}: vertex id {max(ids)} is out of the mesh's "
                                f"{len(vertices)} vertices")
    points = vertices[ids]
    uv = project(camera_matrix, points, shape[1])
    h, w = shape
    if not np.all((uv > 0) & (uv < np.array([w, h]))):  # the official loader asserts it
        raise BiFoldFormatError(f"{where}: the grasped vertices project to {uv.tolist()}, "
                                f"outside the {w} x {h} image; is the camera matrix the "
                                "sequence's?")
    return uv.mean(axis=0) + PIXEL_CENTRE, Y_UP_TO_Z_UP @ points.mean(axis=0)


def _eye_distance(intrinsics: np.ndarray, camera_matrix: np.ndarray,
                  vertices: np.ndarray) -> float:
    """Distance from the camera to the cloth centre along the optical axis: the camera
    matrix less K is the recording's world to Blender's camera (looking down -z)."""
    k = np.eye(4)
    k[:3, :3] = intrinsics
    world_to_camera = np.linalg.inv(k) @ camera_matrix
    centre = np.append(vertices.mean(axis=0), 1.0)
    return float(abs((world_to_camera @ centre)[2]))


def _camera(intrinsics: np.ndarray, shape: tuple[int, int], eye: float) -> Camera:
    h, w = shape
    fov = math.degrees(2.0 * math.atan(0.5 * h / float(intrinsics[1, 1])))
    return Camera(width=w, height=h, fov_deg=fov, eye_height=eye,
                  far=max(Camera.far, 2.0 * eye))


def _final_frame(renders: Renders, sequence: str, last: OfficialAction) -> str:
    """The frame after the last step: its end frame when rendered, else the latest rendered
    frame between its start and end (the renderer draws a few frames after each pick,
    `run_all_renders_actions.py`), else the step's own frame."""
    if renders.has_frame(last.end_frame):
        return last.end_frame
    start, end = frame_index(last.frame), frame_index(last.end_frame)
    between = [f for f in renders.rendered_frames(sequence) if start < frame_index(f) <= end]
    return between[-1] if between else last.frame


def build_episode(renders: Renders, meshes: Meshes, sequence: str,
                  actions: list[OfficialAction], partition: str, seed: int) -> DemoEpisode:
    """The DemoEpisode of one official sequence (module docstring)."""
    category = frame_category(sequence)
    intrinsics = renders.intrinsics(category)
    camera_matrix = renders.camera_matrix(sequence)
    to_z_up = Y_UP_TO_Z_UP.T
    steps = []
    shape: tuple[int, int] | None = None
    eye = 0.0
    context_differs = []
    for index, action in enumerate(actions):
        rgb, depth, mask = renders.frame(action.frame)
        shape = shape or depth.shape
        if depth.shape != shape:
            raise BiFoldFormatError(f"frame {action.frame} is {depth.shape}, the sequence's "
                                    f"first {shape}")
        before = meshes.vertices(action.frame)
        after = meshes.vertices(action.end_frame)
        if index == 0:
            eye = _eye_distance(intrinsics, camera_matrix, before)
        moves = {}
        for arm, move in zip(ARM_NAMES, action.moves, strict=True):
            if move is None:
                continue
            where = f"{action.row} ({arm} arm)"
            released = meshes.vertices(move.end_frame)
            pick_px, pick_world = _arm_pixels(camera_matrix, before, move.grip_from,
                                              depth.shape, where)
            place_px, place_world = _arm_pixels(camera_matrix, released, move.grip_to,
                                                depth.shape, where)
            moves[arm] = (pick_px, place_px, pick_world, place_world)
        earlier = tuple(a.frame for a in actions[:index])
        if action.context is not None and tuple(action.context) != earlier:
            context_differs.append(index)
        steps.append(DemoStep.from_arms(
            moves, instruction=action.text, subtask="", index=index,
            training=action.partition == partition, rgb=rgb, depth=depth, mask=mask,
            positions_before=before @ to_z_up, positions_after=after @ to_z_up))
    assert shape is not None
    final = _final_frame(renders, sequence, actions[-1])
    final_rgb, final_depth, final_mask = renders.frame(final)
    if final_depth.shape != shape:
        raise BiFoldFormatError(f"frame {final} is {final_depth.shape}, the sequence's {shape}")
    camera = _camera(intrinsics, shape, eye)
    cloth = {
        "source": SOURCE, "category": category, "sequence": sequence,
        "frames": [a.frame for a in actions], "end_frames": [a.end_frame for a in actions],
        "rows": [a.row for a in actions], "final_frame": final,
        "final_frame_is_end": final == actions[-1].end_frame,
        "context_differs": context_differs,
        "intrinsics": intrinsics.tolist(), "camera_matrix": camera_matrix.tolist(),
    }
    return DemoEpisode(task=f"{SOURCE}_{category.lower()}", subtask="", split=partition,
                       seed=seed, cloth=cloth, camera=camera.to_dict(), steps=tuple(steps),
                       final_rgb=final_rgb, final_depth=final_depth, final_mask=final_mask)


def import_bifold(source: str | os.PathLike, out: str | os.PathLike, *,
                  partition: str = "train", actions: str | None = None,
                  depth_scale: float = DEPTH_SCALE, max_episodes: int | None = None,
                  overwrite: bool = False) -> Path:
    """Write the BiFold dataset at `source` (its `folding` root) as a dataset at `out`."""
    root = require_dir(Path(source), "the BiFold dataset root (the `folding` directory: "
                       "vr_folding_dataset.zarr, renders/, sequential_actions/ or actions/)")
    if not depth_scale > 0:
        raise BiFoldFormatError(f"depth scale must be > 0 (got {depth_scale})")
    if max_episodes is not None and max_episodes < 1:
        raise BiFoldFormatError(f"--max-episodes must be >= 1 (got {max_episodes})")
    renders = Renders(root, depth_scale)
    meshes = Meshes(root)
    sequences, digests, directory = read_sequences(root, partition, actions)
    if not sequences:
        raise BiFoldFormatError(f"{root / directory / (partition + '.csv')} has no action rows")
    chosen = list(sequences)[:max_episodes]
    parameters = {"source": SOURCE, "task": SOURCE, "partition": partition,
                  "actions": directory, "depth_scale": depth_scale, "episodes": len(chosen),
                  "csv_sha256": digests}
    with tqdm(chosen, desc=f"BiFold {partition} sequences", unit="seq",
              disable=not progress_enabled()) as bar, \
            DatasetWriter(out, parameters, software_versions(), overwrite=overwrite) as writer:
        for seed, sequence in enumerate(bar):
            writer.add_episode(build_episode(renders, meshes, sequence, sequences[sequence],
                                             partition, seed))
    return Path(out)
