"""Demonstration datasets: round trip, atomic writes, errors, cache, byte determinism."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harness.data import (
    DatasetError,
    DatasetWriter,
    DemoDataset,
    DemoEpisode,
    DemoStep,
    dataset_path_for,
    find_or_none,
    software_versions,
)

PARAMS = {"task": "tshirt", "split": "train", "episodes": 3, "seed": 0,
          "sim": {"preset": "tiny", "vertices_per_side": 9}, "camera": {"width": 8, "height": 6}}
VERSIONS = {"fold-harness": "0.1.0", "zarr": "test"}


STEP_FIELDS = ("rgb", "depth", "mask", "arm_active", "arm_pick_px", "arm_place_px",
               "arm_pick_world", "arm_place_world", "positions_before", "positions_after")


def make_step(rng: np.random.Generator, h: int = 6, w: int = 8, n: int = 5, k: int = 0,
              training: bool = True, arm: str = "right") -> DemoStep:
    return DemoStep.one_arm(
        arm, rng.uniform(0, w, 2), rng.uniform(0, w, 2), rng.normal(size=3),
        rng.normal(size=3),
        instruction=f"Fold the left sleeve towards the inside. ({k})",
        subtask="left_sleeve" if k % 2 == 0 else "hem",
        index=k, training=training,
        rgb=rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
        depth=rng.uniform(0.6, 0.75, (h, w)).astype(np.float32),
        mask=rng.uniform(size=(h, w)) > 0.5,
        positions_before=rng.normal(size=(n, 3)),
        positions_after=rng.normal(size=(n, 3)),
    )


def final_frame(rng: np.random.Generator, h: int = 6, w: int = 8) -> dict[str, np.ndarray]:
    return {"final_rgb": rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
            "final_depth": rng.uniform(0.6, 0.75, (h, w)).astype(np.float32),
            "final_mask": rng.uniform(size=(h, w)) > 0.5}


def make_episodes(count: int = 3) -> list[DemoEpisode]:
    """Episodes of 2 or 3 steps; episode 1's middle step is a non-training one and its
    last acts with the left arm, so every new field takes both values."""
    rng = np.random.default_rng(7)
    episodes = []
    for e in range(count):
        steps = tuple(make_step(rng, n=5 + e, k=k, training=not (e == 1 and k == 1),
                                arm="left" if (e == 1 and k == 2) else "right")
                      for k in range(2 + e % 2))
        episodes.append(DemoEpisode(
            task="tshirt", subtask="left" if e % 2 else "right", split="train", seed=2 * e,
            cloth={"kind": "tshirt", "width_m": 0.5, "shift_m": (0.01, -0.02)},
            camera={"width": 8, "height": 6, "fov_deg": 45.0}, steps=steps,
            **final_frame(rng)))
    return episodes


def write(path: Path, episodes: list[DemoEpisode], params: dict = PARAMS) -> Path:
    with DatasetWriter(path, params, VERSIONS) as writer:
        for ep in episodes:
            writer.add_episode(ep)
    return path


def assert_episodes_equal(a: DemoEpisode, b: DemoEpisode) -> None:
    assert (a.task, a.subtask, a.split, a.seed) == (b.task, b.subtask, b.split, b.seed)
    assert json.loads(json.dumps(dict(a.cloth))) == dict(b.cloth)
    assert dict(a.camera) == dict(b.camera)
    assert a.num_steps == b.num_steps
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert (sa.instruction, sa.subtask, sa.index, sa.training, sa.arms) == (
            sb.instruction, sb.subtask, sb.index, sb.training, sb.arms)
        for name in (*STEP_FIELDS, "pick_px", "place_px", "pick_world", "place_world"):
            x, y = getattr(sa, name), getattr(sb, name)
            assert x.dtype == y.dtype, name
            np.testing.assert_array_equal(x, y, err_msg=name)
    for name in ("final_rgb", "final_depth", "final_mask"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        np.testing.assert_array_equal(x, y, err_msg=name)


def tree_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_round_trip(tmp_path):
    episodes = make_episodes()
    ds = DemoDataset(write(tmp_path / "demos", episodes))
    assert len(ds) == 3 and ds.num_steps == 2 + 3 + 2 and ds.episode_steps == (2, 3, 2)
    assert ds.parameters == json.loads(json.dumps(PARAMS))
    assert ds.versions == VERSIONS
    for i, ep in enumerate(episodes):
        assert_episodes_equal(ep, ds.episode(i))
    assert_episodes_equal(episodes[-1], ds.episode(-1))
    every = list(ds.steps(include_non_training=True))
    assert [(i, j) for i, j, _ in every] == [(0, 0), (0, 1), (1, 0), (1, 1), (1, 2),
                                            (2, 0), (2, 1)]
    np.testing.assert_array_equal(every[3][2].rgb, episodes[1].steps[1].rgb)
    assert every[3][2].positions_after.shape == (6, 3)  # N differs between episodes
    # what trainers iterate over by default: the training steps only, indices kept
    flat = list(ds.steps())
    assert [(i, j) for i, j, _ in flat] == [(0, 0), (0, 1), (1, 0), (1, 2), (2, 0), (2, 1)]
    assert ds.training_steps == tuple((i, j) for i, j, _ in flat)
    assert ds.num_training_steps == 6 and ds.untaught_episodes == 0
    left = ds.episode(1).steps[2]
    assert left.arms == ("left",) and left.arm_active.tolist() == [True, False]
    assert not left.arm_pick_px[1].any()  # the idle arm: zeros, marked inactive
    np.testing.assert_array_equal(left.pick_px, left.arm_pick_px[0])
    np.testing.assert_array_equal(ds.episode(1).depth_after()[-1], episodes[1].final_depth)
    ds.validate()
    with pytest.raises(IndexError):
        ds.episode(3)


def test_stored_dtypes_and_layout(tmp_path):
    import zarr

    path = write(tmp_path / "demos", make_episodes(1))
    root = zarr.open_group(str(path), mode="r")
    attrs = dict(root.attrs)
    assert attrs["format"] == "fold-harness-demos" and attrs["format_version"] == 3
    assert attrs["episode_steps"] == [2] and attrs["training_steps"] == [[0, 1]]
    ep = root["episodes/000000"]
    assert set(dict(ep.attrs)) == {"task", "subtask", "split", "seed", "instructions",
                                   "step_subtasks", "step_indices", "training", "cloth",
                                   "camera"}
    assert ep.attrs["step_indices"] == [0, 1] and ep.attrs["training"] == [True, True]
    expected = {"rgb": ((2, 6, 8, 3), np.uint8), "depth": ((2, 6, 8), np.float32),
                "mask": ((2, 6, 8), np.bool_), "arm_active": ((2, 2), np.bool_),
                "arm_pick_px": ((2, 2, 2), np.float32),
                "arm_place_px": ((2, 2, 2), np.float32),
                "arm_pick_world": ((2, 2, 3), np.float64),
                "arm_place_world": ((2, 2, 3), np.float64),
                "positions_before": ((2, 5, 3), np.float64),
                "positions_after": ((2, 5, 3), np.float64),
                "final_rgb": ((6, 8, 3), np.uint8), "final_depth": ((6, 8), np.float32),
                "final_mask": ((6, 8), np.bool_)}
    for name, (shape, dtype) in expected.items():
        assert ep[name].shape == shape and ep[name].dtype == dtype, name


def test_exception_inside_writer_leaves_nothing(tmp_path):
    path = tmp_path / "demos"
    with pytest.raises(RuntimeError, match="boom"), DatasetWriter(path, PARAMS, VERSIONS) as w:
        w.add_episode(make_episodes(1)[0])
        raise RuntimeError("boom")
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []  # no partial directory left behind either


def test_incomplete_temporary_directory_is_not_a_dataset(tmp_path):
    # what a killed process leaves: the partial sibling, which is never at `path`
    path = tmp_path / "demos"
    writer = DatasetWriter(path, PARAMS, VERSIONS).__enter__()
    writer.add_episode(make_episodes(1)[0])
    partial = next(tmp_path.iterdir())
    assert partial.name.startswith(".demos.partial-") and not path.exists()
    with pytest.raises(DatasetError, match="not a fold-harness demo dataset"):
        DemoDataset(partial)
    writer.__exit__(None, None, None)
    assert len(DemoDataset(path)) == 1 and [p.name for p in tmp_path.iterdir()] == ["demos"]


def test_existing_path_needs_overwrite(tmp_path):
    path = write(tmp_path / "demos", make_episodes(1))
    with pytest.raises(FileExistsError, match="already exists"):
        DatasetWriter(path, PARAMS, VERSIONS)
    with DatasetWriter(path, PARAMS, VERSIONS, overwrite=True) as w:
        for ep in make_episodes(2):
            w.add_episode(ep)
    assert len(DemoDataset(path)) == 2 and [p.name for p in tmp_path.iterdir()] == ["demos"]


def test_add_episode_outside_context_is_an_error(tmp_path):
    with pytest.raises(RuntimeError, match="context manager"):
        DatasetWriter(tmp_path / "d", PARAMS, VERSIONS).add_episode(make_episodes(1)[0])


@pytest.mark.parametrize("damage", ["missing", "empty_dir", "garbage_metadata", "other_format",
                                    "future_version", "missing_episode", "missing_array",
                                    "garbled_chunk"])
def test_damaged_datasets_raise_one_line_dataset_error(tmp_path, damage):
    path = tmp_path / "demos"
    if damage == "missing":
        pass
    elif damage == "empty_dir":
        path.mkdir()
    else:
        write(path, make_episodes())
    root_meta = path / "zarr.json" if (path / "zarr.json").exists() else path / ".zattrs"
    if damage == "garbage_metadata":
        root_meta.write_text("{not json")
    elif damage in ("other_format", "future_version"):
        meta = json.loads(root_meta.read_text())
        attrs = meta.get("attributes", meta)
        attrs["format" if damage == "other_format" else "format_version"] = (
            "something-else" if damage == "other_format" else 99)
        root_meta.write_text(json.dumps(meta))
    elif damage == "missing_episode":
        import shutil

        shutil.rmtree(path / "episodes" / "000001")
    elif damage == "missing_array":
        import shutil

        shutil.rmtree(path / "episodes" / "000001" / "depth")
    elif damage == "garbled_chunk":
        chunk = max((p for p in (path / "episodes" / "000001" / "rgb").rglob("*")
                     if p.is_file() and not p.name.startswith((".z", "zarr.json"))),
                    key=lambda p: p.stat().st_size)
        chunk.write_bytes(b"\x00garbage" * 4)
    with pytest.raises(DatasetError) as err:
        ds = DemoDataset(path)
        ds.validate()
    message = str(err.value)
    assert "\n" not in message and str(path) in message
    expected = {"missing": "does not exist", "empty_dir": "not a readable zarr store",
                "garbage_metadata": "not a readable zarr store",
                "other_format": "not a fold-harness demo dataset",
                "future_version": "format_version 99", "missing_episode": "corrupt",
                "missing_array": "episodes/000001/depth/",
                "garbled_chunk": "episodes/000001/rgb/"}[damage]
    assert expected in message


def test_write_is_byte_deterministic(tmp_path):
    a = write(tmp_path / "a", make_episodes())
    b = write(tmp_path / "b", make_episodes())
    files_a, files_b = tree_bytes(a), tree_bytes(b)
    assert len(files_a) > 10
    assert files_a == files_b


def test_parameter_key_order_does_not_matter(tmp_path):
    reordered = dict(reversed(list(PARAMS.items())))
    a = write(tmp_path / "a", make_episodes(1))
    b = write(tmp_path / "b", make_episodes(1), reordered)
    assert tree_bytes(a) == tree_bytes(b)
    assert dataset_path_for(tmp_path, PARAMS) == dataset_path_for(tmp_path, reordered)


def test_cache_by_parameters(tmp_path):
    assert find_or_none(tmp_path, PARAMS) is None
    path = dataset_path_for(tmp_path, PARAMS)
    assert path.parent == tmp_path and path.name.startswith("tshirt-")
    assert len(path.name) == len("tshirt-") + 16
    other = dict(PARAMS, seed=1)
    assert dataset_path_for(tmp_path, other) != path
    write(path, make_episodes())
    found = find_or_none(tmp_path, PARAMS)
    assert found is not None and found.path == path and len(found) == 3
    assert find_or_none(tmp_path, other) is None


def test_cached_dataset_with_other_parameters_names_the_keys(tmp_path):
    path = dataset_path_for(tmp_path, PARAMS)
    stored = dict(PARAMS, seed=5, sim={"preset": "paper", "vertices_per_side": 9})
    write(path, make_episodes(1), stored)  # as if hand-copied or a digest collision
    with pytest.raises(DatasetError, match=r"differing keys: seed, sim\.preset$"):
        find_or_none(tmp_path, PARAMS)
    with pytest.raises(DatasetError, match="differing keys: extra"):
        DemoDataset(path, expected_parameters=dict(stored, extra=1))
    DemoDataset(path, expected_parameters=stored)  # tuples vs lists, key order: equal


def test_records_check_their_arrays():
    rng = np.random.default_rng(0)
    good = make_step(rng)
    assert good.pick_px.dtype == np.float32 and good.pick_world.dtype == np.float64
    fields = {name: getattr(good, name) for name in good.__dataclass_fields__}
    assert good.arm_pick_px.dtype == np.float32 and good.arms == ("right",)
    with pytest.raises(ValueError, match="arm_active marks no arm"):
        DemoStep(**dict(fields, arm_active=np.zeros(2, bool)))
    with pytest.raises(ValueError, match="arm_pick_px of an idle arm must be zeros"):
        DemoStep(**dict(fields, arm_pick_px=np.ones((2, 2))))
    with pytest.raises(ValueError, match="unknown arm 'middle'; valid arms: left, right"):
        DemoStep.one_arm("middle", good.pick_px, good.place_px, good.pick_world,
                         good.place_world, **{k: v for k, v in fields.items()
                                              if not k.startswith("arm_")})
    both = DemoStep(**dict(fields, arm_active=np.ones(2, bool),
                           arm_pick_px=np.ones((2, 2))))
    assert both.arms == ("left", "right")
    with pytest.raises(ValueError, match="acts with 2 arms"):
        _ = both.pick_px
    with pytest.raises(ValueError, match="index must be a step index"):
        DemoStep(**dict(fields, index=-1))
    with pytest.raises(ValueError, match="training must be a bool"):
        DemoStep(**dict(fields, training="yes"))
    with pytest.raises(ValueError, match="rgb must be uint8"):
        DemoStep(**dict(fields, rgb=good.rgb.astype(np.float32)))
    with pytest.raises(ValueError, match="mask must be bool"):
        DemoStep(**dict(fields, mask=good.mask.astype(np.uint8)))
    with pytest.raises(ValueError, match="depth has H"):
        DemoStep(**dict(fields, depth=np.zeros((5, 8), np.float32)))
    with pytest.raises(ValueError, match=r"arm_pick_px must have shape \(2, 2\)"):
        DemoStep(**dict(fields, arm_pick_px=np.zeros(3)))
    with pytest.raises(ValueError, match="at least one step"):
        DemoEpisode(task="t", subtask="s", split="train", seed=0, steps=())
    final = final_frame(rng)
    with pytest.raises(ValueError, match="vertices"):
        DemoEpisode(task="t", subtask="s", split="train", seed=0,
                    steps=(good, make_step(rng, n=7, k=1)), **final)
    with pytest.raises(ValueError, match=r"step 1 has index 0; an episode holds every step"):
        DemoEpisode(task="t", subtask="s", split="train", seed=0, steps=(good, good),
                    **final)
    with pytest.raises(ValueError, match="needs its final frame"):
        DemoEpisode(task="t", subtask="s", split="train", seed=0, steps=(good,))
    with pytest.raises(ValueError, match=r"final_depth must have shape \(H, W\)"):
        DemoEpisode(task="t", subtask="s", split="train", seed=0, steps=(good,),
                    **dict(final, final_depth=np.zeros(3, np.float32)))


def test_parameters_must_be_json(tmp_path):
    with pytest.raises(ValueError, match=r"parameters\.seed is nan"):
        DatasetWriter(tmp_path / "d", dict(PARAMS, seed=float("nan")), VERSIONS)
    with pytest.raises(ValueError, match=r"parameters\.camera is a object"):
        DatasetWriter(tmp_path / "d", dict(PARAMS, camera=object()), VERSIONS)


def test_software_versions():
    v = software_versions()
    assert {"python", "numpy", "zarr"} <= set(v) and all(isinstance(x, str) for x in v.values())


def _rgb_chunks(path: Path, episode: int = 1) -> list[Path]:
    return sorted(p for p in (path / "episodes" / f"{episode:06d}" / "rgb").rglob("*")
                  if p.is_file() and p.name not in ("zarr.json", ".zarray", ".zattrs"))


@pytest.mark.parametrize("check", ["validate", "episode", "verify_files"])
def test_deleted_chunk_is_corrupt_not_zeros(tmp_path, check):
    """A deleted chunk makes the dataset corrupt, though zarr would read it as the fill
    value (a black frame)."""
    path = write(tmp_path / "demos", make_episodes())
    chunk = _rgb_chunks(path)[0]
    chunk.unlink()
    ds = DemoDataset(path)  # opening stays cheap; every read of episode 1 checks its files
    with pytest.raises(DatasetError) as err:
        {"validate": ds.validate, "episode": lambda: ds.episode(1),
         "verify_files": ds.verify_files}[check]()
    rel = chunk.relative_to(path).as_posix()
    assert str(err.value) == (f"{path} is corrupt: {rel} is missing (the manifest lists it); "
                              "delete it to regenerate it")
    ds.episode(0)  # the other episodes stay readable


def test_fill_value_chunks_are_legal_and_unambiguous(tmp_path):
    """zarr 3 skips chunks that hold only the fill value; the manifest does not list them,
    so their absence is what was written, not damage."""
    episodes = make_episodes()
    blank = episodes[1].steps[0]
    fields = {name: getattr(blank, name) for name in blank.__dataclass_fields__}
    steps = (DemoStep(**dict(fields, rgb=np.zeros_like(blank.rgb))), *episodes[1].steps[1:])
    episodes[1] = DemoEpisode(**{**episodes[1].__dict__, "steps": steps})
    path = write(tmp_path / "demos", episodes)
    ds = DemoDataset(path)
    ds.validate()
    assert not ds.episode(1).steps[0].rgb.any()
    chunks = {p.relative_to(path).as_posix() for p in _rgb_chunks(path)}
    listed = {k for k in ds._manifest if k.startswith("episodes/000001/rgb/")}
    assert listed - {"episodes/000001/rgb/zarr.json"} == chunks


def test_extra_file_and_old_version_are_refused(tmp_path):
    path = write(tmp_path / "demos", make_episodes(1))
    (path / "episodes" / "000000" / "stray.bin").write_bytes(b"x")
    with pytest.raises(DatasetError, match=r"stray\.bin is not in the manifest"):
        DemoDataset(path).validate()
    root_meta = path / "zarr.json" if (path / "zarr.json").exists() else path / ".zattrs"
    meta = json.loads(root_meta.read_text())
    attrs = meta.get("attributes", meta)
    attrs["format_version"] = 2  # the previous format: training steps only, no final frame
    del attrs["training_steps"]
    root_meta.write_text(json.dumps(meta))
    with pytest.raises(DatasetError) as err:
        DemoDataset(path)
    assert str(err.value) == (f"{path} has dataset format_version 2; this harness reads "
                              "version 3: delete it and run `harness demos` again to "
                              "regenerate it")


def test_stale_partial_is_removed_but_a_live_writer_is_not(tmp_path):
    """A stale partial directory is removed, a live writer's is not (the killed `harness
    demos` itself is in tests/harness/test_demos)."""
    live = DatasetWriter(tmp_path / "live", PARAMS, VERSIONS).__enter__()
    live_dir = next(p for p in tmp_path.iterdir() if p.name.startswith(".live.partial-"))
    dead = tmp_path / ".dead.partial-123-0123abcd"
    dead.mkdir()
    (dead / ".writer.lock").write_text("")  # nobody holds its lock: the writer was killed
    write(tmp_path / "other", make_episodes(1))  # opening a writer cleans its siblings
    assert not dead.exists() and live_dir.exists()
    live.add_episode(make_episodes(1)[0])
    live.__exit__(None, None, None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["live", "other"]
