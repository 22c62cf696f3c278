"""Deng et al.'s training file `All_{n}.pkl` <-> the harness's demonstration datasets.

Their `create_dataset.py` is the spec. The file is a pickle of a dict of parallel lists:
`depth` (H x W uint8, metric depth x 255), `pick` and `place` ((2,) pixel (u, v)),
`instruction` (str), `success` (0, or 1 for the "done" samples added by `--with_done`) and,
with `--use_rgb`, `rgbs` (H x W x 3 uint8). Only the demonstration (seen, training) steps
go in. With `with_done`, a "single" step is followed by a done sample (pick = place =
(0, 0), the same instruction, the frame after the step); the two steps of a "multi"
primitive are kept together and followed by one done sample.

Export reads the step's primitive from the task's plan (tasks/, rebuilt from the episode's
task, split and seed). Import groups samples into episodes. A done sample closes a step
group (a multi pair or one single step), not an episode, so with done samples the import
joins the groups back into episodes: a group that starts from the frame the previous
done sample shows (the cloth that step left) goes on that episode, and any other starts
a new one, whose final frame is its last done sample's. Without them, nothing in the
file says where an episode ends or what its last step left, so each sample is an
episode of its own whose final frame is unknown (its own frame is repeated, and the
episode's `cloth` says so). Their format holds no particle
positions, masks, world points or task names: the import derives the mask from the depth
as their loader does, the world points through the camera and depth as the harness does
(harness/protocol/actions.py), and stores no vertices.

Depth goes out in FleX's units (conversions.flex_depth): the cloth at FleX's resting
height, the ground at the camera height, so that their `depth * 255` and their agent's
`depth <= 0.996` see a flat cloth. An imported episode's depth is already theirs and goes
back out unchanged, so a re-export is the file imported.

The pickle is read with harness/util/safe_pickle.py, which admits only NumPy arrays, dtypes and
built-in containers: a crafted file is refused before any of its code runs.

The pickle is written with protocol 4 (their Python 3.6 reads at most 4) and arrays
pickled as `numpy.ndarray(shape, dtype, buffer)`, which every NumPy version unpickles.
"""

from __future__ import annotations

import io
import pickle
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from harness.camera import Camera
from harness.compat.softgym.conversions import (
    depth_from_uint8,
    depth_to_uint8,
    flex_depth,
    mask_from_uint8_depth,
)
from harness.data import DatasetWriter, DemoDataset, DemoEpisode, DemoStep, software_versions
from harness.data.episode import ARMS
from harness.protocol.actions import pixel_to_surface
from harness.util.safe_pickle import load as safe_load

KEYS = ("depth", "pick", "place", "instruction", "success")
DONE = np.array([0, 0])
IMPORTED_TASK = "softgym"  # the task name of imported episodes unless one is given
IMPORTED_SOURCE = "deng-all-pkl"  # the `cloth["source"]` of imported episodes
PICKLE_PROTOCOL = 4


# ----------------------------------------------------------------------------- export
def _primitives(episode: DemoEpisode) -> list[str]:
    """Each step's primitive: as recorded on import (whatever `--task` named the episode),
    else from the task plan; "single" where the plan is unknown or no longer matches the
    recorded instructions."""
    recorded = episode.cloth.get("primitives")
    if recorded is not None and len(recorded) == len(episode.steps):
        return [str(p) for p in recorded]
    try:
        from tasks import get_task

        steps = get_task(episode.task).plan(episode.split, episode.seed).steps
    except ValueError:
        steps = ()
    if [s.instruction for s in steps] == episode.instructions:
        return [s.primitive for s in steps]
    n = len(episode.steps)
    if episode.cloth.get("source") == IMPORTED_SOURCE and n == 2:
        return ["multi", "multi"]  # imported before "primitives" was recorded
    return ["single"] * n


def _imported_primitives(n: int) -> list[str]:
    """create_dataset.py closes a multi pair, or one single step, with a done sample."""
    return ["multi", "multi"] if n == 2 else ["single"] * n


def _frames(episode: DemoEpisode) -> list[tuple[np.ndarray, np.ndarray]]:
    """(rgb, depth in FleX's units) before each step, then after the last one."""
    frames = [(s.rgb, s.depth, s.mask) for s in episode.steps]
    frames.append((episode.final_rgb, episode.final_depth, episode.final_mask))
    if episode.cloth.get("source") == IMPORTED_SOURCE:
        return [(rgb, depth) for rgb, depth, _ in frames]
    eye = float(episode.camera.get("eye_height", Camera().eye_height))
    return [(rgb, flex_depth(depth, mask, eye)) for rgb, depth, mask in frames]


def _groups(episode: DemoEpisode) -> Iterator[list[int]]:
    """The step groups create_dataset.py walks: a multi pair, or one step."""
    prims = _primitives(episode)
    i = 0
    while i < len(prims):
        if prims[i] == "multi" and i + 1 < len(prims):
            yield [i, i + 1]
            i += 2
        else:
            yield [i]
            i += 1


def export_deng(dataset: DemoDataset, with_done: bool = False, use_rgb: bool = True,
                n_demos: int | None = None) -> dict[str, list]:
    """The `All_{n}.pkl` dict of a dataset: at most `n_demos` episodes per task, in
    dataset order; steps of one arm only (their format has one picker)."""
    out: dict[str, list] = {key: [] for key in KEYS}
    if use_rgb:
        out["rgbs"] = []
    per_task: dict[str, int] = {}
    for episode in dataset.episodes():
        if n_demos is not None and per_task.get(episode.task, 0) >= n_demos:
            continue
        per_task[episode.task] = per_task.get(episode.task, 0) + 1
        frames = _frames(episode)

        def add(rgb: np.ndarray, depth: np.ndarray, pick: np.ndarray, place: np.ndarray,
                instruction: str, success: int) -> None:
            out["depth"].append(depth_to_uint8(depth))
            out["pick"].append(np.asarray(pick, dtype=np.float64))
            out["place"].append(np.asarray(place, dtype=np.float64))
            out["instruction"].append(instruction)
            out["success"].append(success)
            if use_rgb:
                out["rgbs"].append(np.asarray(rgb, dtype=np.uint8).copy())

        for group in _groups(episode):
            steps = [episode.steps[i] for i in group]
            if not steps[0].training:
                continue
            for i, step in zip(group, steps, strict=True):
                add(*frames[i], step.pick_px, step.place_px, step.instruction, 0)
            if with_done:
                add(*frames[group[-1] + 1], DONE, DONE, steps[-1].instruction, 1)
    return out


class _PortablePickler(pickle.Pickler):
    """Arrays as `numpy.ndarray(shape, dtype, buffer)`: NumPy 2 pickles name
    `numpy._core`, which the NumPy 1 of SoftGym's Python 3.6 cannot import."""

    def reducer_override(self, obj: Any) -> Any:
        if isinstance(obj, np.ndarray) and obj.dtype.kind in "biuf":
            data = np.ascontiguousarray(obj)
            return np.ndarray, (data.shape, data.dtype.str, bytearray(data.tobytes()))
        return NotImplemented


def write_deng_pickle(data: dict[str, list], path: str | Path) -> Path:
    path = Path(path)
    buffer = io.BytesIO()
    _PortablePickler(buffer, protocol=PICKLE_PROTOCOL).dump(data)
    path.write_bytes(buffer.getvalue())
    return path


# ----------------------------------------------------------------------------- import
def read_deng_pickle(path: str | Path) -> dict[str, list]:
    """The dict of an `All_{n}.pkl`, checked: the keys create_dataset.py writes, lists of
    one length (`success` may be missing: all 0)."""
    data = safe_load(path, holds="a Deng/SoftGym dataset")
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a Deng et al. dataset (a dict of lists); got "
                         f"{type(data).__name__}")
    missing = [k for k in ("depth", "pick", "place", "instruction") if k not in data]
    if missing:
        raise ValueError(f"{path} lacks key {missing[0]!r}; valid datasets have "
                         + ", ".join(KEYS) + " (and rgbs)")
    lists = [k for k in (*KEYS, "rgbs") if k in data]
    for key in lists:
        if not isinstance(data[key], (list, tuple, np.ndarray)):
            raise ValueError(f"{path}: {key!r} is {_describe(data[key])}; valid: a list")
    n = len(data["instruction"])
    data.setdefault("success", [0] * n)
    lengths = {k: len(data[k]) for k in (*KEYS, "rgbs") if k in data}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"{path} has lists of different lengths: {lengths}")
    for i in range(n):
        _check_sample(data, i, f"{path}: sample {i}")
    return data


def _check_sample(data: dict[str, list], i: int, where: str) -> None:
    """One-line errors for a sample the import could not read (create_dataset.py writes
    H x W depth, H x W x 3 rgbs, (2,) pixels, a str instruction and an int success)."""
    depth = data["depth"][i]
    if not isinstance(depth, np.ndarray) or depth.ndim != 2 or depth.dtype.kind not in "biuf":
        raise ValueError(f"{where}: depth is {_describe(depth)}; valid: an H x W uint8 array")
    if "rgbs" in data:
        rgb = data["rgbs"][i]
        if (not isinstance(rgb, np.ndarray) or rgb.shape != (*depth.shape, 3)
                or rgb.dtype.kind not in "biuf"):
            raise ValueError(f"{where}: rgbs is {_describe(rgb)}; valid: a uint8 array of "
                             f"shape {(*depth.shape, 3)} (the depth's, by 3)")
    for key in ("pick", "place"):
        try:
            ok = np.asarray(data[key][i], dtype=np.float64).reshape(-1).size >= 2
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"{where}: {key} is {_describe(data[key][i])}; valid: a pixel "
                             "(u, v)")
    if not isinstance(data["instruction"][i], str):
        raise ValueError(f"{where}: instruction is {_describe(data['instruction'][i])}; "
                         "valid: a str")
    if not isinstance(data["success"][i], (int, np.integer, float, np.floating)):
        raise ValueError(f"{where}: success is {_describe(data['success'][i])}; valid: 0 or 1")


def _describe(value: object) -> str:
    if isinstance(value, np.ndarray):
        return f"a {value.dtype} array of shape {value.shape}"
    name = type(value).__name__
    return f"{'an' if name[0] in 'aeiou' else 'a'} {name}"


def _sample_groups(success: list) -> list[tuple[list[int], int | None]]:
    """(sample indices, the done sample closing them or None), in file order."""
    groups: list[tuple[list[int], int | None]] = []
    if not any(int(s) for s in success):
        return [([i], None) for i in range(len(success))]
    pending: list[int] = []
    for i, s in enumerate(success):
        if int(s):
            groups.append((pending, i))
            pending = []
        else:
            pending.append(i)
    groups += [([i], None) for i in pending]
    return [g for g in groups if g[0]]


def _same_frame(data: dict[str, list], i: int, j: int) -> bool:
    return (np.array_equal(data["depth"][i], data["depth"][j])
            and ("rgbs" not in data or np.array_equal(data["rgbs"][i], data["rgbs"][j])))


Group = tuple[list[int], int | None]  # (sample indices, the done sample closing them)


def _episode_groups(data: dict[str, list]) -> list[list[Group]]:
    """The step groups of each episode, in file order: a group continues the episode
    whose last done sample shows its first frame (create_dataset.py writes the frame
    after a step both as the done sample and as the next step's), else starts one."""
    episodes: list[list[Group]] = []
    for group in _sample_groups(list(data["success"])):
        done = episodes[-1][-1][1] if episodes else None
        if done is not None and _same_frame(data, done, group[0][0]):
            episodes[-1].append(group)
        else:
            episodes.append([group])
    return episodes


def import_deng(path: str | Path, out: str | Path, camera: Camera | None = None,
                task: str = IMPORTED_TASK, overwrite: bool = False) -> Path:
    """Write the `All_{n}.pkl` at `path` as a harness dataset at `out`."""
    data = read_deng_pickle(path)
    camera = camera or Camera()
    arm = ARMS.index("right")  # unimanual steps act with the right arm (harness.types)

    def frame(i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d8 = np.asarray(data["depth"][i], dtype=np.uint8)
        depth = depth_from_uint8(d8)
        rgb = (np.asarray(data["rgbs"][i], dtype=np.uint8) if "rgbs" in data
               else np.repeat(d8[..., None], 3, axis=2))
        return rgb, depth, mask_from_uint8_depth(d8)

    parameters = {"source": IMPORTED_SOURCE, "file": Path(path).name, "task": task,
                  "samples": len(data["instruction"]), "camera": camera.to_dict()}
    with DatasetWriter(out, parameters, software_versions(), overwrite=overwrite) as writer:
        for seed, groups in enumerate(_episode_groups(data)):
            indices = [i for group, _ in groups for i in group]
            steps = []
            for k, i in enumerate(indices):
                rgb, depth, mask = frame(i)
                pick = np.asarray(data["pick"][i], dtype=np.float64)[:2]
                place = np.asarray(data["place"][i], dtype=np.float64)[:2]
                steps.append(DemoStep.one_arm(
                    ARMS[arm], pick, place, pixel_to_surface(camera, depth, tuple(pick)),
                    pixel_to_surface(camera, depth, tuple(place)),
                    instruction=str(data["instruction"][i]), subtask="", index=k,
                    training=True, rgb=rgb, depth=depth, mask=mask,
                    positions_before=np.zeros((0, 3)), positions_after=np.zeros((0, 3))))
            done = groups[-1][1]
            final = frame(done if done is not None else indices[-1])
            writer.add_episode(DemoEpisode(
                task=task, subtask="", split="train", seed=seed,
                cloth={"source": IMPORTED_SOURCE, "final_frame_known": done is not None,
                       "primitives": [p for group, _ in groups
                                      for p in _imported_primitives(len(group))]},
                camera=camera.to_dict(), steps=tuple(steps), final_rgb=final[0],
                final_depth=final[1], final_mask=final[2]))
    return Path(out)
