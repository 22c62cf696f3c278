"""Both gripper styles on the real simulator: Deng's single-vertex picker and the arc."""

import numpy as np
import pytest

from harness.sim.config import PICK_PLACE_STYLES, get_preset
from harness.sim.protocol import GripperMove, PickPlaceParams
from harness.sim.pybullet_backend import PyBulletClothSim
from harness.sim.reference_episodes import SIDE, keypoint, tiny
from harness.sim.trajectory import lift_move_lower_path


def test_style_is_validated_and_part_of_the_cache_key():
    with pytest.raises(ValueError, match=r"'fling'.*arc.*deng") as info:
        get_preset("tiny").replace(pick_place_style="fling")
    assert "\n" not in str(info.value)
    keys = {get_preset("tiny").replace(pick_place_style=s).key()["pick_place_style"]
            for s in PICK_PLACE_STYLES}
    assert keys == set(PICK_PLACE_STYLES)


def test_lift_move_lower_path_goes_up_across_and_down():
    start, end = np.array([0.0, 0.0, 0.002]), np.array([0.2, 0.0, 0.006])
    path = lift_move_lower_path(start, end, 0.1)
    # up 0.104 to 0.1 above the higher end, across 0.2, down 0.1
    assert path.length == pytest.approx(0.104 + 0.2 + 0.1)
    np.testing.assert_allclose(path.at(0.0), start)
    np.testing.assert_allclose(path.at(1.0), end)
    np.testing.assert_allclose(path.at(0.104 / path.length), [0.0, 0.0, 0.106], atol=1e-12)
    assert path.angle_at(0.5) == 0.0


def test_a_faster_carry_moves_only_the_across_part_faster():
    start, end = np.array([0.0, 0.0, 0.0]), np.array([0.2, 0.0, 0.0])
    path = lift_move_lower_path(start, end, 0.1)  # up 0.1, across 0.2, down 0.1
    assert path.duration(0.1) == pytest.approx(4.0)
    assert path.duration(0.1, carry_scale=2.0) == pytest.approx(1.0 + 1.0 + 1.0)
    # a third of the time: the lift is done; two thirds: across is done
    assert path.fraction_at(1 / 3, 0.1, 2.0) == pytest.approx(0.25)
    assert path.fraction_at(2 / 3, 0.1, 2.0) == pytest.approx(0.75)
    assert path.fraction_at(0.5, 0.1, 1.0) == pytest.approx(0.5)


def test_a_faster_carry_takes_fewer_steps_and_lands_the_corner(settled):
    mesh, x0 = settled
    pick = keypoint(mesh, x0, "bottom_right")
    place = pick + np.array([-0.12, 0.10, 0.0])
    corner = mesh.keypoints[mesh.keypoint_names.index("bottom_right")]
    steps, landed = {}, {}
    for scale in (1.0, 3.0):
        with PyBulletClothSim(tiny().replace(carry_speed_scale=scale)) as sim:
            sim.load_cloth(mesh.with_vertices(x0))
            report = sim.pick_and_place([GripperMove(tuple(pick), tuple(place))],
                                        PickPlaceParams())
            steps[scale] = report.move_steps
            landed[scale] = np.linalg.norm(sim.positions()[corner, :2] - place[:2])
    # 0.1 up, 0.156 across, 0.1 down: the across part at 3x takes a third of its steps
    assert steps[3.0] < 0.8 * steps[1.0]
    assert landed[3.0] < 0.015


@pytest.mark.parametrize("style", PICK_PLACE_STYLES)
def test_each_style_lands_the_corner_and_leaves_far_cloth(settled, style):
    mesh, x0 = settled
    config = tiny().replace(pick_place_style=style)
    pick = keypoint(mesh, x0, "bottom_right")
    place = pick + np.array([-0.12, 0.10, 0.0])
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh.with_vertices(x0))
        report = sim.pick_and_place([GripperMove(tuple(pick), tuple(place))],
                                    PickPlaceParams())
        x = sim.positions()
    corner = mesh.keypoints[mesh.keypoint_names.index("bottom_right")]
    assert corner in report.grasped_vertices[0]
    if style == "deng":
        assert len(report.grasped_vertices[0]) == 1
    assert np.linalg.norm(x[corner, :2] - place[:2]) < 0.015
    far = np.linalg.norm(x0[:, :2] - pick[:2], axis=1) > 0.75 * SIDE
    assert np.linalg.norm(x[far] - x0[far], axis=1).max() < 0.015


def test_deng_picker_takes_the_nearest_vertex_within_reach_only(settled):
    mesh, x0 = settled
    config = tiny().replace(pick_place_style="deng")
    with PyBulletClothSim(config) as sim:
        sim.load_cloth(mesh.with_vertices(x0))
        pick = x0[40] + np.array([0.004, -0.003, 0.0])
        report = sim.pick_and_place([GripperMove(tuple(pick), tuple(pick))],
                                    PickPlaceParams(lift_height=0.02))
        assert report.grasped_vertices[0].tolist() == [40]
        # beyond reach: the centre sits picker_height up, so 5 cm aside is out of reach
        off = (float(x0[:, 0].max()) + 0.05, 0.0, 0.0)
        report = sim.pick_and_place([GripperMove(off, (0.0, 0.0, 0.0))], PickPlaceParams())
        assert report.empty_grasp
