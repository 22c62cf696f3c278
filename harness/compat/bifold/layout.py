"""The released BiFold bimanual dataset on disk, read as its official loader reads it.

The spec is the official code (github.com/Barbany/bifold): `bifold/data/
bimanual_dataset.py` (`BimanualDataset.__init__`, `get_info_from_action`, `project`,
`get_mask_from_depth`), `bifold/data/bimanual_dataset_sequential.py`
(`BimanualDatasetSequential`, which adds the `context` column), the CSV writer
`bifold/data/create_dataset_partitions.py` (`main`, `create_context`), the action parser
`bifold/data/vr_folding_utils.py` (`create_groups_df`, `add_actions_to_dataset`), the
renderer `scripts/rendering/render_view_blenderproc.py` and `bifold/conf/dataset/
bimanual*.yaml` (image_size 384, depth_scale 1000). The tree, under the dataset root
(`${dataset_root}/folding` in their config):

    vr_folding_dataset.zarr/<Category>/samples/<frame>/mesh/cloth_verts   (N, 3) vertices,
                                       the VR-Folding recording (y up), one group per frame
    actions/{train,test}.csv, sequential_actions/{train,test}.csv   one row per action
    renders/<Category>/colors/<frame>.png        RGB
    renders/<Category>/depth/<frame>.png         uint16, metres x depth_scale
    renders/<Category>/intrinsics.npy            3 x 3 K
    renders/<Category>/camera_matrix/<seq>.npy   4 x 4: [K 0] @ world_to_camera @ Rx(90)

A frame is named `<cloth3d id>_<Category>_<instance>_<sample>`, e.g.
`00087_Tshirt_000014_000295`; its sequence (one VR recording, one camera) is the name
without the last part. An action row names, per arm, its start and end frames and the
grasped vertex ids at the start (`*_grip_from`) and at release (`*_grip_to`); an idle arm's
cells are empty. Nothing here imports pandas: the CSVs are pandas' `to_csv` output, read
with the standard library, and the list cells are Python literals (`ast.literal_eval`,
where the official code calls `eval`).
"""

from __future__ import annotations

import ast
import csv
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

ARM_NAMES = ("left", "right")
ZARR_DIR = "vr_folding_dataset.zarr"
RENDERS_DIR = "renders"
ACTION_DIRS = ("sequential_actions", "actions")  # the sequential loader's first
PARTITIONS = ("train", "test")
DEPTH_SCALE = 1000.0  # bifold/conf/dataset/bimanual.yaml
ARM_COLUMNS = ("start_idx", "grip_from", "grip_to", "end_idx")
REQUIRED_COLUMNS = (*(f"{arm}_{part}" for arm in ARM_NAMES for part in ARM_COLUMNS), "text")
# render_view_blenderproc.py composes the camera matrix with this rotation: the recording's
# y-up world into Blender's (and the harness's) z-up one
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


class BiFoldFormatError(ValueError):
    """A source that is not the released BiFold layout; one line naming the path."""


@dataclass(frozen=True)
class ArmMove:
    """One arm's part of an official action row."""

    start_frame: str
    end_frame: str
    grip_from: tuple[int, ...]
    grip_to: tuple[int, ...]


@dataclass(frozen=True)
class OfficialAction:
    """One row of an actions CSV: the arms that move (ARM_NAMES order, None idle), the
    instruction, the official `context` column (None when the file has none), and where
    the row came from."""

    moves: tuple[ArmMove | None, ArmMove | None]
    text: str
    context: tuple[str, ...] | None
    partition: str
    row: str

    @property
    def frame(self) -> str:
        """The frame the action is observed at: the earlier arm's start, the left on a tie
        (`get_info_from_action`)."""
        starts = [m.start_frame for m in self.moves if m is not None]
        return min(starts, key=frame_index)

    @property
    def end_frame(self) -> str:
        """The frame after the action: the later arm's end, the right on a tie
        (`get_last_frame_from_action`)."""
        ends = [m.end_frame for m in self.moves if m is not None]
        return max(reversed(ends), key=frame_index)


def frame_index(frame: str) -> int:
    return int(frame.rsplit("_", 1)[1])


def frame_sequence(frame: str) -> str:
    return frame.rsplit("_", 1)[0]


def frame_category(frame: str) -> str:
    """The garment category of a frame or sequence name (`get_info_from_action`)."""
    return frame.split("_")[1]


def _check_frame(frame: str, where: str) -> str:
    parts = frame.split("_")
    if len(parts) < 4 or not parts[-1].isdigit():
        raise BiFoldFormatError(f"{where}: frame {frame!r} is not <cloth3d id>_<Category>_"
                                "<instance>_<sample> (e.g. 00087_Tshirt_000014_000295)")
    return frame


def _vertex_ids(cell: str, where: str) -> tuple[int, ...]:
    try:
        value = ast.literal_eval(cell)
    except (SyntaxError, ValueError) as err:
        raise BiFoldFormatError(f"{where}: {cell!r} is not a list of vertex ids") from err
    if (not isinstance(value, (list, tuple)) or not value
            or not all(isinstance(v, int) and v >= 0 for v in value)):
        raise BiFoldFormatError(f"{where}: {cell!r} is not a non-empty list of vertex ids")
    return tuple(value)


def _context(cell: str, where: str) -> tuple[str, ...]:
    try:
        value = ast.literal_eval(cell)
    except (SyntaxError, ValueError) as err:
        raise BiFoldFormatError(f"{where}: context {cell!r} is not a list of frames") from err
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise BiFoldFormatError(f"{where}: context {cell!r} is not a list of frames")
    return tuple(_check_frame(v, where) for v in value)


def _row_action(row: dict[str, str], partition: str, where: str) -> OfficialAction:
    moves: list[ArmMove | None] = []
    for arm in ARM_NAMES:
        start = row[f"{arm}_start_idx"].strip()
        if not start:  # pandas writes the idle arm's None as an empty cell
            moves.append(None)
            continue
        moves.append(ArmMove(
            start_frame=_check_frame(start, where),
            end_frame=_check_frame(row[f"{arm}_end_idx"].strip(), where),
            grip_from=_vertex_ids(row[f"{arm}_grip_from"], f"{where} {arm}_grip_from"),
            grip_to=_vertex_ids(row[f"{arm}_grip_to"], f"{where} {arm}_grip_to")))
    if moves == [None, None]:
        raise BiFoldFormatError(f"{where}: neither arm has a start frame")
    if len({frame_sequence(m.start_frame) for m in moves if m is not None}) != 1:
        raise BiFoldFormatError(f"{where}: the two arms' frames are of different sequences")
    context = row.get("context")
    index = row.get("", "") or where  # pandas' index column has an empty header
    return OfficialAction(moves=(moves[0], moves[1]), text=row["text"],
                          context=None if context is None else _context(context, where),
                          partition=partition, row=f"{partition}.csv row {index}")


def read_actions(path: Path, partition: str) -> list[OfficialAction]:
    """The rows of one partition CSV, in file order."""
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            missing = [c for c in REQUIRED_COLUMNS if c not in (reader.fieldnames or ())]
            if missing:
                raise BiFoldFormatError(f"{path} is not a BiFold actions CSV: no column "
                                        f"{', '.join(missing)}")
            return [_row_action(row, partition, f"{path} row {n}")
                    for n, row in enumerate(reader, start=2)]
    except OSError as err:
        raise BiFoldFormatError(f"{path}: {err.strerror or err}") from err
    except (UnicodeDecodeError, csv.Error) as err:
        raise BiFoldFormatError(f"{path} is not a readable CSV: {err}") from err


def require_dir(path: Path, what: str) -> Path:
    if not path.is_dir():
        state = "does not exist" if not path.exists() else "is not a directory"
        raise BiFoldFormatError(f"{path} {state}; expected {what}")
    return path


def actions_dir(root: Path, name: str | None) -> Path:
    """`root/<name>`, or the first of ACTION_DIRS there when `name` is None."""
    if name is not None:
        if name not in ACTION_DIRS:
            raise BiFoldFormatError(f"unknown actions directory {name!r}; valid: "
                                    f"{', '.join(ACTION_DIRS)}")
        return require_dir(root / name, "the official train.csv / test.csv of actions")
    for candidate in ACTION_DIRS:
        if (root / candidate).is_dir():
            return root / candidate
    raise BiFoldFormatError(f"{root} has no {' or '.join(ACTION_DIRS)} directory; expected "
                            "the BiFold dataset root (the `folding` directory of the Zenodo "
                            "release, with vr_folding_dataset.zarr beside it)")


class Renders:
    """`renders/<Category>/`: frames, intrinsics and per-sequence camera matrices."""

    def __init__(self, root: Path, depth_scale: float) -> None:
        self.root = require_dir(root / RENDERS_DIR, "the official renders/<Category>/ tree")
        self.depth_scale = depth_scale
        self._rendered: dict[str, dict[str, list[str]]] = {}

    def _file(self, path: Path, what: str) -> Path:
        if not path.is_file():
            raise BiFoldFormatError(f"{path} does not exist; expected {what}")
        return path

    def intrinsics(self, category: str) -> np.ndarray:
        return self._matrix(self.root / category / "intrinsics.npy", (3, 3), "the 3 x 3 K")

    def camera_matrix(self, sequence: str) -> np.ndarray:
        path = self.root / frame_category(sequence) / "camera_matrix" / f"{sequence}.npy"
        return self._matrix(path, (4, 4), "the sequence's 4 x 4 camera matrix")

    def _matrix(self, path: Path, shape: tuple[int, int], what: str) -> np.ndarray:
        try:
            value = np.load(self._file(path, what), allow_pickle=False)
        except ValueError as err:
            raise BiFoldFormatError(f"{path} is not a .npy array: {err}") from err
        if value.shape != shape or value.dtype.kind not in "fiu":
            raise BiFoldFormatError(f"{path} has shape {value.shape}; expected {what}")
        return value.astype(np.float64)

    def has_frame(self, frame: str) -> bool:
        return (self.root / frame_category(frame) / "colors" / f"{frame}.png").is_file()

    def rendered_frames(self, sequence: str) -> list[str]:
        """The sequence's rendered frames, in time order (one directory listing per
        category, sorted, so the answer does not depend on the filesystem)."""
        category = frame_category(sequence)
        if category not in self._rendered:
            index: dict[str, list[str]] = {}
            colors = self.root / category / "colors"
            names = sorted(os.listdir(colors)) if colors.is_dir() else []
            for name in names:
                if name.endswith(".png"):
                    index.setdefault(frame_sequence(name[:-4]), []).append(name[:-4])
            self._rendered[category] = {k: sorted(v, key=frame_index)
                                        for k, v in index.items()}
        return self._rendered[category].get(sequence, [])

    def frame(self, frame: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb uint8, depth float32 metres, mask bool) as the official loader reads them:
        depth = PNG / depth_scale, and the mask is every pixel short of the image's
        largest depth (`get_mask_from_depth`: the renders have no background object)."""
        category = frame_category(frame)
        rgb = self._image(self.root / category / "colors" / f"{frame}.png", "RGB")
        raw = self._image(self.root / category / "depth" / f"{frame}.png", None)
        if raw.ndim != 2 or raw.dtype.kind not in "iu":
            raise BiFoldFormatError(f"{self.root / category / 'depth' / frame}.png is not a "
                                    "one-channel integer depth PNG")
        if raw.shape != rgb.shape[:2]:
            raise BiFoldFormatError(f"frame {frame}: depth is {raw.shape}, RGB "
                                    f"{rgb.shape[:2]}")
        depth = (raw.astype(np.float64) / self.depth_scale).astype(np.float32)
        return rgb, depth, depth != depth.max()

    def _image(self, path: Path, mode: str | None) -> np.ndarray:
        self._file(path, "a rendered frame of an action (renders/<Category>/colors|depth)")
        try:
            with Image.open(path) as image:
                if mode is not None and image.mode != mode:
                    image = image.convert(mode)
                return np.array(image)
        except OSError as err:
            raise BiFoldFormatError(f"{path} is not a readable PNG: {err}") from err


class Meshes:
    """`vr_folding_dataset.zarr/<Category>`: each frame's cloth vertices."""

    def __init__(self, root: Path) -> None:
        self.root = require_dir(root / ZARR_DIR, "the VR-Folding zarr store (Hugging Face "
                                "robotflow/vr-folding) the official loader projects from")
        self._groups: dict[str, Any] = {}

    def vertices(self, frame: str) -> np.ndarray:
        """(N, 3) float64 vertices of `frame`, in the recording's y-up frame."""
        import zarr

        category = frame_category(frame)
        where = self.root / category / "samples" / frame / "mesh" / "cloth_verts"
        try:
            if category not in self._groups:
                self._groups[category] = zarr.open_group(str(self.root / category), mode="r")
            verts = np.asarray(self._groups[category]["samples"][frame]["mesh"]["cloth_verts"][...],
                               dtype=np.float64)
        except (KeyError, FileNotFoundError, ValueError, TypeError) as err:
            raise BiFoldFormatError(f"{where} is not readable; expected the frame's (N, 3) "
                                    f"cloth vertices ({type(err).__name__})") from err
        if verts.ndim != 2 or verts.shape[1] != 3:
            raise BiFoldFormatError(f"{where} has shape {verts.shape}; expected (N, 3)")
        return verts


def project(camera_matrix: np.ndarray, points: np.ndarray, width: int) -> np.ndarray:
    """(k, 3) recording-frame points -> (k, 2) pixels in the official convention (`project`:
    divide by the third row, then mirror u about the image width)."""
    homogeneous = np.column_stack([points, np.ones(len(points))])
    projected = homogeneous @ camera_matrix.T
    uv = projected[:, :2] / projected[:, 2:3]
    uv[:, 0] = width - uv[:, 0]
    return uv
