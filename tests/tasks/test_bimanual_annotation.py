"""The annotation pipeline of `tasks.bimanual` on our real meshes and a real simulated fold.

Canonical coordinates (range, per-category normalisation, carried by vertex id through
deformation), thresholds on known vertices, named parts, the appendix's templates and their
split, filling and the one-arm suffix.
"""

from __future__ import annotations

import random

import numpy as np
import pytest

from harness.sim.garments import CLOTH_KINDS, make_cloth_mesh
from harness.sim.mesh import ClothMesh, placed
from harness.sim.outlines import GARMENT_OUTLINES
from tasks.bimanual import (
    PAPER_TABLES,
    PickerLocation,
    annotate,
    annotate_grasps,
    canonical_coordinates,
    grasp_part,
    locations,
    parts,
    picker_location,
    place_vertices,
    semantic,
    template_set,
    templates,
    vertex_location,
    vertex_parts,
    with_one_arm,
)
from tasks.bimanual import heuristics as h
from tasks.bimanual.annotate import GARMENT_WORDS
from tasks.language import template_fields
from tasks.protocol_data import template_sets

SIZES = [(0.4, 0.3), (0.6, 0.5)]


def _canonical(mesh: ClothMesh, width: float, height: float) -> np.ndarray:
    return np.array(canonical_coordinates(mesh.vertices, width, height))


def _kp(mesh: ClothMesh, name: str) -> int:
    return int(mesh.keypoints[mesh.keypoint_names.index(name)])


# ---------------------------------------------------------------- canonical coordinates


def test_every_table_covers_the_simulator_s_cloth_kinds() -> None:
    assert locations.CLOTH_KINDS == CLOTH_KINDS
    for table in (semantic.THRESHOLDS, parts.PART_RULES, GARMENT_WORDS):
        assert set(table) == set(CLOTH_KINDS)


@pytest.mark.parametrize("kind", CLOTH_KINDS)
@pytest.mark.parametrize(("width", "height"), SIZES)
def test_canonical_coordinates_are_per_vertex_in_the_unit_cube(kind: str, width: float,
                                                               height: float) -> None:
    mesh = make_cloth_mesh(kind, width, height, 11)
    c = _canonical(mesh, width, height)
    assert c.shape == (mesh.num_vertices, 3)
    assert c.min() >= 0.0 and c.max() <= 1.0
    np.testing.assert_allclose(c, mesh.nocs, atol=1e-12)  # the mesh's own NOCS
    # the template spans the unit square left to right and up to the top
    assert c[:, 0].min() == pytest.approx(0.0) and c[:, 0].max() == pytest.approx(1.0)
    assert c[:, 1].max() == pytest.approx(1.0)
    assert np.all(c[:, 2] == 0.5)  # front/rear: one flat layer


@pytest.mark.parametrize("kind", sorted(GARMENT_OUTLINES))
def test_canonical_coordinates_are_the_categorys_template_whatever_the_size(kind: str) -> None:
    outline = GARMENT_OUTLINES[kind]()
    for width, height in [(0.4, 0.3), (0.3, 0.5), (0.8, 0.8)]:
        mesh = make_cloth_mesh(kind, width, height, 11)
        c = _canonical(mesh, width, height)
        np.testing.assert_allclose(c[mesh.keypoints, :2], outline.keypoints + 0.5, atol=1e-12)
    # the same garment scaled keeps every vertex's coordinates
    small, big = make_cloth_mesh(kind, 0.4, 0.3, 11), make_cloth_mesh(kind, 0.6, 0.45, 11)
    np.testing.assert_allclose(_canonical(small, 0.4, 0.3), _canonical(big, 0.6, 0.45),
                               atol=1e-9)


def test_canonical_coordinates_refuse_a_mesh_that_is_not_at_rest() -> None:
    mesh = make_cloth_mesh("rectangle", 0.4, 0.2, 9)
    turned = placed(mesh, 90.0, (0.05, 0.0))
    with pytest.raises(ValueError, match=r"outside the 0.4 x 0.2 extent.*rest mesh"):
        canonical_coordinates(turned.vertices, 0.4, 0.2)
    with pytest.raises(ValueError, match=r"must be positive"):
        canonical_coordinates(mesh.vertices, 0.0, 0.2)


def test_labels_travel_with_vertex_ids_through_deformation() -> None:
    """Turn the T-shirt upside down and fold its hem over its top: by id, nothing changes."""
    width, height = 0.5, 0.4
    mesh = make_cloth_mesh("tshirt", width, height, 13)
    c = _canonical(mesh, width, height)
    before = [vertex_location(c, i, "tshirt") for i in range(mesh.num_vertices)]
    x = placed(mesh, 180.0, (0.1, -0.2)).vertices.copy()
    low = x[:, 1] > -0.2  # after the turn, the canonical bottom lies at world +y
    x[low, 1] = -0.4 - x[low, 1]  # fold it back over the rest (mirror about y = -0.2)
    x[low, 2] = 0.01
    # Thresholding positions would now call the whole shirt one half; ids still tell apart.
    assert [vertex_location(c, i, "tshirt") for i in range(mesh.num_vertices)] == before
    # A place read off the deformed start mesh takes the canonical label of what is there:
    # the left sleeve tip, turned to world +x, is still "top left".
    tip = _kp(mesh, "left_sleeve_tip")
    assert place_vertices(x, [x[tip] + [0.001, 0.0, 0.0]]) == (tip,)
    assert vertex_location(c, tip, "tshirt") == PickerLocation("top", "left")


# ---------------------------------------------------------------- thresholds and parts

KEYPOINT_LOCATIONS = {
    "tshirt": {"left_sleeve_tip": ("top", "left"), "right_sleeve_tip": ("top", "right"),
               "left_hem": ("bottom", "left"), "right_shoulder": ("top", "right")},
    "trousers": {"left_waist_outer": ("top", "left"), "right_hem_outer": ("bottom", "right"),
                 "left_hem_inner": ("bottom", "left")},
    "skirt": {"waist_right": ("top", "right"), "hem_left": ("bottom", "left")},
    "top": {"left_strap": ("top", "left"), "hem_right": ("bottom", "right")},
    "square": {"top_left": ("top", "left"), "bottom_right": ("bottom", "right"),
               "center": ("top", "right")},  # on both centre lines: ">= 0.5" (official)
}

KEYPOINT_PARTS = {
    "tshirt": {"left_sleeve_tip": "left sleeve", "right_sleeve_tip": "right sleeve",
               "left_shoulder": "body", "left_centre": "body", "right_hem": "body"},
    "trousers": {"left_waist_outer": "waistband", "right_waist_inner": "waistband",
                 "left_hem_outer": "left leg", "left_hem_inner": "left leg",
                 "right_hem_inner": "right leg", "right_hem_outer": "right leg"},
    "skirt": {"waist_left": "waistband", "hem_right_middle": "hem", "hem_left": "hem"},
    "top": {"left_strap": "left strap", "right_strap": "right strap", "left_armpit": "body",
            "hem_left": "body"},
    "square": {"top_left": "body"},
}


@pytest.mark.parametrize("kind", sorted(KEYPOINT_LOCATIONS))
def test_known_vertices_get_their_semantic_location_and_part(kind: str) -> None:
    mesh = make_cloth_mesh(kind, 0.5, 0.4, 13)
    c = _canonical(mesh, 0.5, 0.4)
    for name, (v, hz) in KEYPOINT_LOCATIONS[kind].items():
        assert vertex_location(c, _kp(mesh, name), kind) == PickerLocation(v, hz), name
    parts = vertex_parts(c, kind)
    for name, part in KEYPOINT_PARTS[kind].items():
        assert parts[_kp(mesh, name)] == part, name
        assert grasp_part(c, [_kp(mesh, name)], kind) == part


def test_sleeves_and_legs_are_where_the_template_puts_them() -> None:
    shirt = make_cloth_mesh("tshirt", 0.5, 0.4, 17)
    c = _canonical(shirt, 0.5, 0.4)
    parts = np.array(vertex_parts(c, "tshirt"))
    sleeve = np.isin(parts, ["left sleeve", "right sleeve"])
    # sleeves lie between the cuff's lowest and highest points (outline: 0.07..0.45)
    assert sleeve.sum() > 0 and np.all(c[sleeve, 1] > 0.5 + 0.07 - 1e-9)
    assert np.all((parts == "left sleeve") == (c[:, 0] < 0.23 - 1e-9))
    assert np.all((parts == "right sleeve") == (c[:, 0] > 0.77 + 1e-9))
    shoulder, armpit = _kp(shirt, "left_shoulder"), np.argmin(np.abs(c[:, 0] - 0.23)
                                                              + np.abs(c[:, 1] - 0.65))
    assert parts[shoulder] == parts[armpit] == "body"  # on the seam: body
    trousers = make_cloth_mesh("trousers", 0.5, 0.4, 17)
    t = _canonical(trousers, 0.5, 0.4)
    tparts = np.array(vertex_parts(t, "trousers"))
    # nothing of the left leg crosses the centre line, and the crotch is its top
    left = tparts == "left leg"
    assert np.all(t[left, 0] < 0.5) and np.all(t[left, 1] < 0.65)


def test_a_grasp_takes_the_majority_and_ties_go_to_the_low_side() -> None:
    mesh = make_cloth_mesh("square", 0.4, 0.4, 9)  # 9 x 9 grid, row-major from top-left
    c = _canonical(mesh, 0.4, 0.4)
    top_left, top_right, bottom_left = 0, 8, 72
    assert picker_location(c, [top_left, top_left, top_right], "square") == \
        PickerLocation("top", "left")
    assert picker_location(c, [top_right, top_right, bottom_left], "square") == \
        PickerLocation("top", "right")
    # 1 of 2 on the right and 1 of 2 at the top is no strict majority: left, bottom
    assert picker_location(c, [top_right, bottom_left], "square") == \
        PickerLocation("bottom", "left")


def test_grasp_errors_are_one_line() -> None:
    c = _canonical(make_cloth_mesh("square", 0.4, 0.4, 9), 0.4, 0.4)
    for args, match in [(([], "square"), r"at least one vertex"),
                        (([81], "square"), r"\[81\] out of range for 81"),
                        (([0], "dress"), r"'dress'.*tshirt")]:
        with pytest.raises(ValueError, match=match) as info:
            picker_location(c, *args)
        assert "\n" not in str(info.value)


# ---------------------------------------------------------------- templates


def test_paper_tables_have_their_sizes_and_fields() -> None:
    assert {k: len(v) for k, v in PAPER_TABLES.items()} == {"sleeves": 20, "refine": 6,
                                                            "fold": 20}
    fields = {k: {template_fields(t) for t in v} for k, v in PAPER_TABLES.items()}
    assert fields == {"sleeves": {("which",)},
                      "refine": {("which", "garment")},
                      "fold": {("garment", "which1", "which2"), ("which1", "garment", "which2")}}
    assert all(t.endswith(".") and t.count(".") == 1 for v in PAPER_TABLES.values() for t in v)


def test_the_split_is_deng_s_for_sleeves_and_folds() -> None:
    deng_sleeves = template_sets("TshirtFold")["1"]
    deng_folds = template_sets("TrousersFold")["1"]
    sleeves, folds, refine = template_set("sleeves"), template_set("fold"), template_set("refine")
    assert (sleeves.seen, sleeves.unseen) == (deng_sleeves.seen, deng_sleeves.unseen)
    as_trousers = [tuple(t.replace("{garment}", "Trousers") for t in s)
                   for s in (folds.seen, folds.unseen)]
    assert as_trousers == [deng_folds.seen, deng_folds.unseen]
    assert sleeves.duplicates_removed == (PAPER_TABLES["sleeves"][-1],)
    assert (len(refine.seen), refine.unseen) == (6, ())
    for ts in (sleeves, folds, refine):
        assert not set(ts.seen) & set(ts.unseen)
    assert templates("fold", "paper") == PAPER_TABLES["fold"]
    with pytest.raises(ValueError, match=r"no unseen templates for 'refine'"):
        templates("refine", "unseen")
    with pytest.raises(ValueError, match=r"'heldout'.*paper, seen, unseen"):
        templates("fold", "heldout")


def test_one_arm_suffix_goes_before_the_full_stop() -> None:
    assert with_one_arm("Fold the top, making sure the bottom right side touches the top "
                        "right side.", "right") == (
        "Fold the top, making sure the bottom right side touches the top right side only "
        "using the right arm.")  # the paper's Fig. "Dataset samples" (b)
    with pytest.raises(ValueError, match=r"'both'.*left, right"):
        with_one_arm("Fold it.", "both")


# ---------------------------------------------------------------- whole annotations

L, R = "left", "right"


def _loc(v: str, hz: str) -> PickerLocation:
    return PickerLocation(v, hz)


def test_a_tshirt_sleeve_pick_gives_a_sleeve_instruction() -> None:
    a = annotate("tshirt", _loc("top", L), _loc("top", L), _loc("top", R), _loc("top", R),
                 random.Random(0))
    assert (a.kind, a.pick.location, a.pick.sleeve, a.place, a.arm) == \
        ("sleeves", "left", True, None, None)
    assert a.template in PAPER_TABLES["sleeves"]
    assert a.instruction == a.template.format(which="left")


def test_same_pick_and_place_is_a_refinement() -> None:
    # pick top-right + bottom-right -> "right"; place likewise -> "right": a refinement
    a = annotate("top", _loc("top", R), _loc("bottom", R), _loc("top", R), _loc("bottom", R),
                 random.Random(1))
    assert (a.kind, a.pick.branch, a.place.branch) == ("refine", h.H_ONLY, h.H_ONLY)
    assert a.instruction == a.template.format(which="right", garment="top")


def test_a_generic_fold_fills_both_locations_and_the_garment() -> None:
    a = annotate("skirt", _loc("top", R), _loc("bottom", R), _loc("top", L), _loc("bottom", L),
                 random.Random(2))
    assert (a.kind, a.pick.location, a.place.location) == ("fold", "right", "left")
    assert a.instruction == a.template.format(which1="right", which2="left", garment="skirt")
    towel = annotate("rectangle", _loc("top", L), _loc("top", R), _loc("bottom", L),
                     _loc("bottom", R), random.Random(2))
    assert "towel" in towel.instruction and "top" in towel.instruction


def test_a_one_arm_action_gets_the_suffix_and_the_same_seed_the_same_words() -> None:
    args = ("tshirt", None, _loc("bottom", R), None, _loc("bottom", L))
    a = annotate(*args, random.Random(5))
    assert a.arm == "right" and a.instruction.endswith(" only using the right arm.")
    # as in the paper's appendix Fig. "Additional qualitative examples on our dataset":
    # "Fold the tshirt in half, with the bottom right side overlapping the bottom left only
    # using the right arm."
    assert (a.pick.location, a.place.location) == ("bottom right", "bottom left")
    assert a.place.branch == h.PLACE_BOTH
    assert a == annotate(*args, random.Random(5))
    texts = {annotate(*args, random.Random(s)).template for s in range(200)}
    assert texts == set(PAPER_TABLES["fold"])  # every template is reachable


def test_a_one_arm_sleeve_reads_like_the_paper_s_example() -> None:
    # the same figure: "Fold the right sleeve towards the body only using the right arm."
    templates_seen = set()
    for seed in range(100):
        a = annotate("tshirt", None, _loc("top", R), None, _loc("top", L), random.Random(seed))
        templates_seen.add(a.instruction)
    assert "Fold the right sleeve towards the body only using the right arm." in templates_seen


def test_pools_draw_only_from_their_side_of_the_split() -> None:
    args = ("tshirt", _loc("top", L), _loc("top", L), _loc("top", R), _loc("top", R))
    for pool in ("seen", "unseen"):
        got = {annotate(*args, random.Random(s), pool=pool).template for s in range(100)}
        assert got == set(getattr(template_set("sleeves"), pool))


def test_annotation_errors_are_one_line() -> None:
    with pytest.raises(ValueError, match=r"'dress'.*tshirt") as info:
        annotate("dress", _loc("top", L), None, _loc("top", R), None, random.Random(0))
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match=r"both a pick and a place"):
        annotate("skirt", _loc("top", L), None, None, None, random.Random(0))
    with pytest.raises(ValueError, match=r"at least one arm"):
        annotate("skirt", None, None, None, None, random.Random(0))


# ---------------------------------------------------------------- on the real simulator


def test_a_simulated_bimanual_fold_is_annotated_from_its_grasps() -> None:
    """Hem up to the shoulders with both arms, then the folded hem again with one arm."""
    from harness.sim.config import get_preset
    from harness.sim.protocol import GripperMove, PickPlaceParams
    from harness.sim.pybullet_backend import PyBulletClothSim

    config = get_preset("tiny")
    width, height = 0.4, 0.32
    mesh = make_cloth_mesh("tshirt", width, height, config.vertices_per_side)
    c = canonical_coordinates(mesh.vertices, width, height)
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh)
        sim.settle()
        x0 = sim.positions()
        moves = [GripperMove(tuple(x0[_kp(mesh, a)]), tuple(x0[_kp(mesh, b)]))
                 for a, b in (("left_hem", "left_shoulder"), ("right_hem", "right_shoulder"))]
        report = sim.pick_and_place(moves, PickPlaceParams(require_grasp=True))
        x1 = sim.positions()
        grasps = [(g, x1[g]) for g in report.grasped_vertices]
        first = annotate_grasps("tshirt", c, x0, grasps[0], grasps[1], random.Random(0))
        # the folded hem now lies at the top; by id it is still the bottom
        hem = _kp(mesh, "left_hem")
        assert x1[hem, 1] > x0[_kp(mesh, "left_centre"), 1]
        move = GripperMove(tuple(x1[hem]), tuple(x1[hem] + [0.0, -0.08, 0.0]))
        second_report = sim.pick_and_place([move], PickPlaceParams(require_grasp=True))
        x2 = sim.positions()
        g = second_report.grasped_vertices[0]
        second = annotate_grasps("tshirt", c, x1, (g, x2[g]), None, random.Random(0))
    assert (first.kind, first.pick.location, first.place.location) == ("fold", "bottom", "top")
    assert (first.pick.branch, first.place.branch) == (h.V_ONLY, h.V_ONLY)
    assert first.arm is None and "tshirt" in first.instruction
    assert second.pick.location == "bottom left" and second.arm == "left"
    assert second.instruction.endswith(" only using the left arm.")


def test_the_pictures_script_draws_a_kind(tmp_path) -> None:
    pytest.importorskip("matplotlib")
    import importlib.util
    from pathlib import Path

    from PIL import Image

    path = Path(__file__).resolve().parents[2] / "docs" / "bimanual_pictures.py"
    spec = importlib.util.spec_from_file_location("bimanual_pictures", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = module.draw("tshirt", tmp_path / "tshirt.png")
    image = Image.open(out)
    assert image.size == (800, 300)
    assert len(image.getcolors(256)) > 8  # the four locations, the parts, the edges
