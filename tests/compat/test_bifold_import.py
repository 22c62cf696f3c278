"""`harness import-bifold`: the official BiFold layout (written here by bifold_tree.py) as
a demo dataset, read back step by step and arm by arm, byte-identical when repeated,
refused in one line when it is not that layout, and trained on by a tiny BiFold."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main
from harness.compat.bifold.importer import import_bifold
from harness.data import DemoDataset
from tests.compat import bifold_tree as tree


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    return tree.write_tree(tmp_path_factory.mktemp("bifold") / "folding")


@pytest.fixture(scope="module")
def imported(source, tmp_path_factory) -> DemoDataset:
    return DemoDataset(import_bifold(source, tmp_path_factory.mktemp("out") / "data"))


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    for file in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(str(file.relative_to(path)).encode() + b"\0" + file.read_bytes())
    return h.hexdigest()


def test_one_episode_per_sequence_with_its_steps_in_time_order(imported):
    assert len(imported) == 2
    assert imported.episode_steps == (3, 2)
    assert imported.parameters["partition"] == "train"
    for episode, sequence in zip(imported.episodes(), tree.SEQUENCES, strict=True):
        rows = [tree.ROWS[i] for i in tree.SEQUENCES[sequence]]
        assert episode.cloth["sequence"] == sequence
        assert episode.task == f"bifold_{sequence.split('_')[1].lower()}"
        assert episode.instructions == [r.text for r in rows]
        assert episode.cloth["frames"] == [r.frame for r in rows]
        # the test partition's step is context, not a demonstration
        assert [s.training for s in episode.steps] == [r.partition == "train" for r in rows]
        assert [s.arms for s in episode.steps] == [
            tuple(a for a, m in (("left", r.left), ("right", r.right)) if m) for r in rows]


def test_pixels_world_points_and_frames_match_the_recording(imported):
    for episode, sequence in zip(imported.episodes(), tree.SEQUENCES, strict=True):
        for step, i in zip(episode.steps, tree.SEQUENCES[sequence], strict=True):
            row = tree.ROWS[i]
            rgb, depth = tree.render(sequence, row.frame)
            np.testing.assert_array_equal(step.rgb, rgb)
            np.testing.assert_allclose(step.depth, depth / 1000.0, rtol=1e-6)
            np.testing.assert_array_equal(step.mask, depth != tree.BACKGROUND)
            np.testing.assert_allclose(step.positions_before,
                                       tree.z_up(tree.vertices(row.frame)), atol=1e-12)
            for a, arm in enumerate((row.left, row.right)):
                if arm is None:
                    assert not step.arm_active[a] and not step.arm_pick_px[a].any()
                    continue
                # the pick on the step's frame (the earlier arm's start), the place on the
                # arm's own end frame, the grasped vertices' mean
                picked = tree.vertices(row.frame)[arm.grip_from]
                placed = tree.vertices(arm.end)[arm.grip_to]
                np.testing.assert_allclose(step.arm_pick_px[a],
                                           tree.pixels(sequence, picked).mean(0), atol=1e-3)
                np.testing.assert_allclose(step.arm_place_px[a],
                                           tree.pixels(sequence, placed).mean(0), atol=1e-3)
                np.testing.assert_allclose(step.arm_pick_world[a], tree.z_up(picked).mean(0))
                np.testing.assert_allclose(step.arm_place_world[a], tree.z_up(placed).mean(0))
                u, v = step.arm_pick_px[a]
                assert step.mask[int(v), int(u)]  # a grasped vertex is on the cloth


def test_final_frame_context_and_camera_records(imported):
    tshirt, trousers = imported.episodes()
    assert tshirt.cloth["final_frame"] == tree.name(tree.TSHIRT, 130)  # the end, rendered
    assert tshirt.cloth["final_frame_is_end"]
    # the end frame (90) has no render: the last one before it after the step's start
    assert trousers.cloth["final_frame"] == tree.name(tree.TROUSERS, 60)
    assert not trousers.cloth["final_frame_is_end"]
    np.testing.assert_array_equal(trousers.final_rgb,
                                  tree.render(tree.TROUSERS, trousers.cloth["final_frame"])[0])
    # the official context of the second trousers step lists a dropped action's frame
    assert tshirt.cloth["context_differs"] == [] and trousers.cloth["context_differs"] == [1]
    for episode, sequence in ((tshirt, tree.TSHIRT), (trousers, tree.TROUSERS)):
        assert episode.camera["width"] == episode.camera["height"] == tree.SIZE
        assert episode.camera["fov_deg"] == pytest.approx(34.0)
        centre = tree.opencv_camera(sequence, tree.vertices(episode.cloth["frames"][0]).mean(
            0, keepdims=True))[0, 2]
        assert episode.camera["eye_height"] == pytest.approx(centre)
        np.testing.assert_allclose(episode.cloth["camera_matrix"], tree.camera_matrix(sequence))


def test_both_arms_are_taught(imported):
    assert imported.training_arms() == ("left", "right")
    assert imported.training_steps == ((0, 0), (0, 2), (1, 0), (1, 1))


def test_the_test_partition_and_the_same_bytes_twice(source, tmp_path):
    test = DemoDataset(import_bifold(source, tmp_path / "test", partition="test"))
    assert len(test) == 1 and test.training_steps == ((0, 1),)
    assert test.training_arms() == ("left",)
    moved = tmp_path / "elsewhere" / "folding"
    shutil.copytree(source, moved)
    a = import_bifold(source, tmp_path / "a")
    b = import_bifold(moved, tmp_path / "b")
    assert _digest(a) == _digest(b)


def test_the_command_imports(source, tmp_path, capsys):
    out = tmp_path / "data"
    assert main(["import-bifold", str(source), "--out", str(out), "--no-progress",
                 "--max-episodes", "1"]) == 0
    assert "1 episodes, 2 demonstration steps of 3; arms left, right" in capsys.readouterr().out
    assert len(DemoDataset(out)) == 1
    assert main(["import-bifold", str(source), "--out", str(out), "--no-progress"]) == 2
    assert "already exists; remove it or pass --overwrite" in capsys.readouterr().err
    assert main(["import-bifold", str(source), "--out", str(out), "--no-progress",
                 "--overwrite"]) == 0
    assert len(DemoDataset(out)) == 2


def _broken(source: Path, tmp_path: Path, change) -> Path:
    copy = tmp_path / "folding"
    shutil.copytree(source, copy)
    change(copy)
    return copy


@pytest.mark.parametrize(("change", "expected"), [
    (lambda p: shutil.rmtree(p), "does not exist; expected the BiFold dataset root"),
    (lambda p: shutil.rmtree(p / "vr_folding_dataset.zarr"), "expected the VR-Folding zarr"),
    (lambda p: shutil.rmtree(p / "sequential_actions"), "has no sequential_actions or actions"),
    (lambda p: (p / "renders" / "Tshirt" / "colors" / "00001_Tshirt_000000_000060.png").unlink(),
     "00001_Tshirt_000000_000060.png does not exist; expected a rendered frame"),
    (lambda p: (p / "renders" / "Trousers" / "camera_matrix" / f"{tree.TROUSERS}.npy").unlink(),
     "expected the sequence's 4 x 4 camera matrix"),
    (lambda p: (p / "sequential_actions" / "train.csv").write_text("a,b\n1,2\n"),
     "train.csv is not a BiFold actions CSV: no column left_start_idx"),
    (lambda p: shutil.rmtree(p / "vr_folding_dataset.zarr" / "Trousers"),
     "cloth_verts is not readable; expected the frame's (N, 3) cloth vertices"),
], ids=["no-root", "no-zarr", "no-actions", "no-render", "no-camera", "bad-csv", "no-mesh"])
def test_a_source_not_in_the_official_layout_is_one_line(source, tmp_path, capsys, change,
                                                        expected):
    broken = _broken(source, tmp_path, change)
    assert main(["import-bifold", str(broken), "--out", str(tmp_path / "out"),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and "\n" not in err and err.startswith("harness: error: ")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_tiny_bifold_trains_one_epoch_on_it(imported, tmp_path):
    """About half a minute on 2 cores: the MiniLM text tower and one epoch of 4 samples."""
    pytest.importorskip("torch")
    pytest.importorskip("transformers")
    from harness.methods.registry import get_method

    out = tmp_path / "bifold"
    assert main(["train", "--method", "bifold", "--method-preset", "tiny", "--dataset",
                 str(imported.path), "--out", str(out), "--device", "cpu",
                 "--no-progress"]) == 0
    training = json.loads((out / "training.json").read_text())
    assert training["dataset_parameters"]["source"] == "bifold"
    policy = get_method("bifold").load(out)
    assert policy.config["arms"] == "both"  # the left arm moves, so the two-arm heads
