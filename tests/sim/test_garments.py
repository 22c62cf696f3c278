"""Garment meshes: shape, keypoint placement, triangle quality, conformity, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from harness.sim.garments import (
    CLOTH_KINDS,
    GARMENT_KINDS,
    make_cloth_mesh,
    resample_outline,
    scaled_outline,
)
from harness.sim.outlines import GARMENT_OUTLINES
from harness.sim.polygon_mesher import min_angles

SIZES = {"tshirt": (0.5, 0.42), "trousers": (0.4, 0.55), "skirt": (0.45, 0.4),
         "top": (0.4, 0.45)}
RESOLUTIONS = (9, 17)


def _polygon_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _min_angle_deg(mesh) -> float:
    return float(np.min(min_angles(mesh.vertices[:, :2], mesh.faces)))


def test_min_angles_of_known_triangles():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2], [0.0, 1.0], [3.0, 0.0]])
    faces = np.array([[0, 1, 2], [0, 1, 3], [0, 4, 3]])  # equilateral, right isosceles, 3:1
    np.testing.assert_allclose(min_angles(xy, faces),
                               [60.0, 45.0, np.degrees(np.arctan(1 / 3))])


@pytest.fixture(scope="module", params=[(k, n) for k in GARMENT_KINDS for n in RESOLUTIONS],
                ids=lambda p: f"{p[0]}-{p[1]}")
def garment(request):
    kind, n = request.param
    w, h = SIZES[kind]
    return make_cloth_mesh(kind, w, h, n), w, h, n


def kp(mesh, name: str) -> np.ndarray:
    return mesh.vertices[mesh.keypoints[mesh.keypoint_names.index(name)], :2]


def test_kinds_listed():
    assert set(CLOTH_KINDS) == {"square", "rectangle", "tshirt", "trousers", "skirt", "top"}
    assert set(GARMENT_KINDS) == set(GARMENT_OUTLINES)


def test_unknown_kind_is_a_one_line_value_error():
    with pytest.raises(ValueError, match=r"'hat'.*valid kinds: square, rectangle, tshirt") as e:
        make_cloth_mesh("hat", 0.3, 0.3, 9)
    assert "\n" not in str(e.value)


def test_well_formed(garment):
    mesh, w, h, _ = garment
    n = mesh.num_vertices
    assert mesh.vertices.shape == (n, 3) and mesh.vertices.dtype == np.float64
    assert np.all(mesh.vertices[:, 2] == 0.0)
    assert mesh.faces.dtype == np.int64 and mesh.faces.min() >= 0 and mesh.faces.max() < n
    assert len(np.unique(mesh.faces)) == n  # no vertex left out of the mesh
    assert mesh.keypoints.shape == (8,) and mesh.keypoints.dtype == np.int64
    assert len(set(mesh.keypoints.tolist())) == 8 and len(mesh.keypoint_names) == 8
    # extent and centring: the bounding box is exactly (width, height) about the origin
    lo, hi = mesh.vertices[:, :2].min(0), mesh.vertices[:, :2].max(0)
    np.testing.assert_allclose(lo, [-w / 2, -h / 2], atol=1e-12)
    np.testing.assert_allclose(hi, [w / 2, h / 2], atol=1e-12)


def test_faces_counter_clockwise_from_above(garment):
    mesh = garment[0]
    v, f = mesh.vertices, mesh.faces
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert np.all(normals[:, 2] > 0)


def test_triangle_quality(garment):
    # the mesher refines to 30 deg (as Triangle did); a little slack for rounding
    assert _min_angle_deg(garment[0]) >= 29.5


def _edge_triangle_counts(mesh) -> dict[tuple[int, int], int]:
    f = mesh.faces
    pairs = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    edges, counts = np.unique(pairs, axis=0, return_counts=True)
    return {(int(a), int(b)): int(c) for (a, b), c in zip(edges, counts, strict=True)}


def test_conforms_to_the_outline(garment):
    """The first `num_boundary_vertices` vertices are the outline in order; every outline
    edge is a mesh edge with one triangle, and no other edge is on the border."""
    mesh = garment[0]
    nb = mesh.metadata["num_boundary_vertices"]
    counts = _edge_triangle_counts(mesh)
    outline = {tuple(sorted((i, (i + 1) % nb))) for i in range(nb)}
    assert all(counts.get(e) == 1 for e in outline)
    assert {e for e, c in counts.items() if c == 1} == outline
    assert max(counts.values()) == 2  # manifold
    # one piece without holes: a disc has Euler characteristic 1
    assert mesh.num_vertices - len(counts) + len(mesh.faces) == 1


def test_boundary_keeps_the_resampled_outline(garment):
    """Every resampled outline vertex is a boundary vertex, in order; vertices the mesher
    added to the boundary lie on an outline edge."""
    mesh, w, h, n = garment
    outline = GARMENT_OUTLINES[mesh.kind]()
    resampled = resample_outline(outline.points * [w, h], outline.fixed, max(w, h) / (n - 1))
    border = mesh.vertices[:mesh.metadata["num_boundary_vertices"], :2]
    where = [int(np.flatnonzero(np.all(border == p, axis=1))[0]) for p in resampled]
    assert where == sorted(where) and where[0] == 0
    for k, (i, j) in enumerate(zip(where, [*where[1:], len(border)], strict=True)):
        a, b = resampled[k], resampled[(k + 1) % len(resampled)]
        for q in border[i + 1:j]:
            cross = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
            assert abs(cross) < 1e-12 and 0 < np.dot(q - a, b - a) < np.dot(b - a, b - a)


def test_area_matches_outline(garment):
    mesh, w, h, _ = garment
    outline, _ = scaled_outline(mesh.kind, w, h)
    assert _polygon_area(outline) > 0  # counter-clockwise outline
    assert mesh.area() == pytest.approx(_polygon_area(outline), rel=0.01)


def test_vertex_count_comparable_to_grid(garment):
    mesh = garment[0]
    assert 40 <= mesh.num_vertices <= 500
    # edges near the target length (which the grid uses as its spacing)
    target = mesh.metadata["edge_length"]
    e = mesh.edges()
    lengths = np.linalg.norm(mesh.vertices[e[:, 0]] - mesh.vertices[e[:, 1]], axis=1)
    assert 0.6 * target < np.median(lengths) < 1.3 * target


def test_keypoints_are_exact_outline_points(garment):
    mesh, w, h, _ = garment
    _, expected = scaled_outline(mesh.kind, w, h)
    np.testing.assert_array_equal(mesh.keypoint_positions()[:, :2], expected)


def test_nocs_and_uvs(garment):
    mesh, w, h, _ = garment
    assert mesh.nocs.shape == (mesh.num_vertices, 3) and mesh.uvs.shape == (mesh.num_vertices, 2)
    assert mesh.nocs.min() >= 0.0 and mesh.nocs.max() <= 1.0
    np.testing.assert_allclose(mesh.nocs[:, 2], 0.5)
    np.testing.assert_allclose(mesh.nocs[:, :2], mesh.vertices[:, :2] / [w, h] + 0.5)
    np.testing.assert_array_equal(mesh.uvs, mesh.nocs[:, :2])


def test_deterministic(garment):
    mesh, w, h, n = garment
    again = make_cloth_mesh(mesh.kind, w, h, n)
    for name in ("vertices", "faces", "keypoints", "nocs", "uvs"):
        np.testing.assert_array_equal(getattr(mesh, name), getattr(again, name))
    assert mesh.keypoint_names == again.keypoint_names


@pytest.mark.parametrize("n", RESOLUTIONS)
def test_tshirt_keypoints(n):
    w, h = SIZES["tshirt"]
    m = make_cloth_mesh("tshirt", w, h, n)
    x = m.vertices[:, 0]
    # sleeve tips are the leftmost / rightmost points; left = image left = world -x
    assert kp(m, "left_sleeve_tip")[0] == x.min() and kp(m, "right_sleeve_tip")[0] == x.max()
    assert m.keypoint_names[2] == "left_sleeve_tip" and m.keypoint_names[5] == "right_sleeve_tip"
    k = m.keypoint_positions()[:, :2]
    # sleeve folds 2->3 and 5->4 stay on their own side and move towards the centre line
    assert k[2, 0] < k[3, 0] < 0 < k[4, 0] < k[5, 0]
    assert abs(k[3, 0]) < 0.15 * w and k[3, 1] == k[2, 1] and k[4, 1] == k[5, 1]
    # hem folds 6->0 and 7->1: each hem corner straight up to the shoulder on its side
    assert k[6, 0] == k[0, 0] < 0 < k[1, 0] == k[7, 0]
    assert k[6, 1] == k[7, 1] == m.vertices[:, 1].min() and k[0, 1] > k[2, 1]
    # mirror symmetric
    np.testing.assert_allclose(k[[1, 0, 5, 4, 3, 2, 7, 6]] * [-1, 1], k, atol=1e-12)


@pytest.mark.parametrize("n", RESOLUTIONS)
def test_trousers_keypoints(n):
    w, h = SIZES["trousers"]
    m = make_cloth_mesh("trousers", w, h, n)
    k = m.keypoint_positions()[:, :2]
    top, bottom = m.vertices[:, 1].max(), m.vertices[:, 1].min()
    assert np.all(k[:4, 1] == top) and np.all(k[4:, 1] == bottom)
    # waistband and hems left to right: outer, inner, inner, outer
    assert np.all(np.diff(k[:4, 0]) > 0) and np.all(np.diff(k[4:, 0]) > 0)
    # leg over leg, 0->3 and 4->7, is a fold about the centre line that carries 1 onto 2
    np.testing.assert_allclose(k[[3, 2, 1, 0, 7, 6, 5, 4]] * [-1, 1], k, atol=1e-12)
    # waist to hem 2->6 is vertical, on the right leg's inner edge
    assert k[2, 0] == k[6, 0] > 0
    # two legs: no cloth between the inner hems 5 and 6 near the hem
    centroids = m.vertices[m.faces].mean(axis=1)
    near_hem = centroids[centroids[:, 1] < bottom + 0.2 * h]
    assert np.all(np.abs(near_hem[:, 0]) > 0.5 * k[6, 0])


@pytest.mark.parametrize("kind", ["skirt", "top"])
def test_skirt_and_top_keypoints(kind):
    w, h = SIZES[kind]
    m = make_cloth_mesh(kind, w, h, 17)
    k = m.keypoint_positions()[:, :2]
    assert np.all(np.diff(k[:4, 0]) > 0) and np.all(np.diff(k[4:, 0]) > 0)
    assert k[:4, 1].min() > k[4:, 1].max()  # top row above the hem row
    assert k[4, 0] < k[5, 0] < 0 < k[6, 0] < k[7, 0]
    np.testing.assert_allclose(k[[3, 2, 1, 0, 7, 6, 5, 4]] * [-1, 1], k, atol=1e-12)


def test_grid_kinds_unchanged():
    m = make_cloth_mesh("square", 0.3, 0.3, 9)
    assert m.num_vertices == 81 and m.keypoint_names[0] == "top_left"
    np.testing.assert_allclose(m.keypoint_positions()[0, :2], [-0.15, 0.15])
