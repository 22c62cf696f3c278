"""Pick-and-place on the real simulator with a tiny cloth."""

import inspect

import numpy as np
import pytest

from harness.sim.errors import EmptyGraspError
from harness.sim.protocol import ClothSim, GripperMove, PickPlaceParams
from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.reference_episodes import SIDE, keypoint, tiny


@pytest.fixture
def sim(settled):
    mesh, x = settled
    s = PyBulletClothSim(tiny())
    s.load_cloth(mesh.with_vertices(x))
    yield s
    s.close()


def test_backend_has_every_protocol_method_with_its_signature():
    """The backend offers each of ClothSim's methods with the same parameters, defaults
    and (resolved) annotations, so code written against the protocol runs on it.
    (`isinstance` on a runtime-checkable protocol checks only that the names exist.)"""
    methods = [n for n, v in vars(ClothSim).items() if callable(v) and not n.startswith("_")]
    assert {"load_cloth", "settle", "positions", "pick_and_place", "render"} <= set(methods)
    for name in methods:
        want = inspect.signature(getattr(ClothSim, name), eval_str=True)
        got = inspect.signature(getattr(PyBulletClothSim, name), eval_str=True)
        assert got == want, f"PyBulletClothSim.{name}{got} differs from ClothSim.{name}{want}"


def test_positions_keep_mesh_order_and_lie_flat(settled):
    mesh, x = settled
    assert x.shape == (mesh.num_vertices, 3) and x.dtype == np.float64
    assert np.abs(x[:, :2] - mesh.vertices[:, :2]).max() < 5e-3
    assert x[:, 2].min() > 0.0 and x[:, 2].max() < 5e-3


def test_grasped_corner_lands_on_target_and_far_cloth_stays(sim, settled):
    mesh, x0 = settled
    pick = keypoint(mesh, x0, "bottom_right")
    place = pick + np.array([-0.12, 0.10, 0.0])
    report = sim.pick_and_place([GripperMove(tuple(pick), tuple(place))], PickPlaceParams())
    x = sim.positions()
    corner = mesh.keypoints[mesh.keypoint_names.index("bottom_right")]
    assert corner in report.grasped_vertices[0]
    assert not report.empty_grasp and report.move_steps > 0
    assert np.linalg.norm(x[corner, :2] - place[:2]) < 0.01
    far = np.linalg.norm(x0[:, :2] - pick[:2], axis=1) > 0.75 * SIDE
    assert np.linalg.norm(x[far] - x0[far], axis=1).max() < 0.01


def test_two_grippers_fold_in_half(sim, settled):
    mesh, x0 = settled
    moves = [GripperMove(tuple(keypoint(mesh, x0, f"bottom_{s}")),
                         tuple(keypoint(mesh, x0, f"top_{s}"))) for s in ("left", "right")]
    report = sim.pick_and_place(moves, PickPlaceParams(lift_height=0.12))
    assert len(report.grasped_vertices) == 2 and not report.empty_grasp
    x = sim.positions()
    bottom = x0[:, 1] < -0.01
    assert x[bottom, 1].mean() > 0.04  # the bottom half now lies over the top half
    assert x[:, 1].min() > -0.03


def test_off_cloth_pick_is_an_explicit_empty_grasp(sim):
    x0 = sim.positions()
    move = GripperMove((0.5, 0.5, 0.0), (0.0, 0.0, 0.0))
    report = sim.pick_and_place([move], PickPlaceParams())
    assert report.empty_grasp and len(report.grasped_vertices[0]) == 0
    assert report.move_steps == 0
    np.testing.assert_array_equal(sim.positions(), x0)
    with pytest.raises(EmptyGraspError, match="grasped no vertex"):
        sim.pick_and_place([move], PickPlaceParams(require_grasp=True))


def test_save_and_restore_state(sim):
    state = sim.save_state()
    x0 = state.positions
    sim.pick_and_place([GripperMove(tuple(x0[0]), (0.0, 0.0, 0.0))], PickPlaceParams())
    assert np.abs(sim.positions() - x0).max() > 0.05
    sim.restore_state(state)
    np.testing.assert_allclose(sim.positions(), x0, atol=1e-6)
    sim.settle(0.5)  # velocities left from the fold must not throw the cloth around
    assert np.abs(sim.positions() - x0).max() < 0.01
