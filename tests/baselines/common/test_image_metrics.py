"""The paper's Table II image metrics (baselines/common/image_metrics.py; docs/protocol.md,
"Image metrics (Table II)") on hand-made maps whose answers are known: a perfect map, a
shifted one, idle arms, ties and a pick scored over candidate points."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.common.image_metrics import (
    ArmPrediction,
    HeadMap,
    Truth,
    ecdf_at,
    keypoint_scores,
    summarise,
)

SIZE = 64


def peaked(u: float, v: float) -> np.ndarray:
    """A map that falls off with the distance from (u, v): its argmax is that pixel."""
    cols, rows = np.meshgrid(np.arange(SIZE) + 0.5, np.arange(SIZE) + 0.5)
    return -np.hypot(cols - u, rows - v)


def arm(pick, place, acting=True, shift=(0.0, 0.0)) -> ArmPrediction:
    """An arm predicting `pick` and `place` moved by `shift`, from maps peaked there."""
    p = (pick[0] + shift[0], pick[1] + shift[1])
    q = (place[0] + shift[0], place[1] + shift[1])
    return ArmPrediction(acting, HeadMap(p, peaked(*p)), HeadMap(q, peaked(*q)))


def truth(left=None, right=None) -> Truth:
    """Per arm (pick, place) or None for an idle arm (its row zeros, as the dataset)."""
    rows = [left or ((0.0, 0.0), (0.0, 0.0)), right or ((0.0, 0.0), (0.0, 0.0))]
    return Truth((left is not None, right is not None),
                 np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))


LEFT = ((10.5, 20.5), (40.5, 20.5))
RIGHT = ((12.5, 44.5), (42.5, 44.5))


def test_a_perfect_two_arm_prediction_scores_full_marks():
    prediction = {"left": arm(*LEFT), "right": arm(*RIGHT)}
    scores = keypoint_scores(prediction, truth(LEFT, RIGHT))
    assert [s.key for s in scores] == ["left_pick", "left_place", "right_pick",
                                       "right_place"]
    summary = summarise(scores)
    assert summary == {"ap_5": 100.0, "ap_10": 100.0, "ap_20": 100.0, "ap_50": 100.0,
                       "kp_mse_px": 0.0, "quantile": 100.0, "keypoints": 4,
                       "acting_keypoints": 4}


def test_a_shift_of_six_pixels_fails_only_the_five_pixel_threshold():
    prediction = {"left": arm(*LEFT, shift=(6.0, 0.0)), "right": arm(*RIGHT, shift=(0, 6))}
    summary = summarise(keypoint_scores(prediction, truth(LEFT, RIGHT)))
    assert summary["ap_5"] == 0.0 and summary["ap_10"] == summary["ap_50"] == 100.0
    assert summary["kp_mse_px"] == pytest.approx(6.0)  # the mean distance, not squared
    # the demonstrated pixel is 6 px from the peak: every pixel nearer scores higher
    quantile = np.mean(peaked(16.5, 20.5) <= peaked(16.5, 20.5)[20, 10])
    assert summary["quantile"] < 100.0
    assert keypoint_scores(prediction, truth(LEFT, RIGHT))[0].quantile == pytest.approx(
        quantile)


def test_thresholds_are_strict_and_targets_snap_to_their_pixel():
    """Exactly 5 px misses AP_5 (the official `<`); a demonstrated pixel inside a pixel
    counts as that pixel's centre, as the official code rounds its targets."""
    demo = truth(right=((20.9, 30.1), (20.2, 30.7)))
    five = {"right": arm((25.5, 30.5), (20.5, 35.5))}
    (pick, place) = keypoint_scores(five, demo)
    assert pick.distance == place.distance == 5.0 and not pick.hits[0] and pick.hits[1]
    near = {"right": arm((24.5, 30.5), (20.5, 34.5))}
    assert all(s.hits[0] for s in keypoint_scores(near, demo))


def test_idle_arms_count_for_ap_only_and_must_be_left_idle():
    """An arm idle in the demonstration is a hit at every threshold when the model leaves
    it idle and a miss when it acts, and has no distance or quantile; an arm that should
    act but is left idle misses even where its maps are right."""
    demo = truth(right=RIGHT)
    left_idle = {"left": arm(*LEFT, acting=False), "right": arm(*RIGHT)}
    summary = summarise(keypoint_scores(left_idle, demo))
    assert summary["ap_5"] == 100.0 and summary["acting_keypoints"] == 2
    assert summary["kp_mse_px"] == 0.0 and summary["quantile"] == 100.0
    left_acts = {"left": arm(*LEFT), "right": arm(*RIGHT)}
    assert summarise(keypoint_scores(left_acts, demo))["ap_50"] == 50.0
    right_idle = {"left": arm(*LEFT, acting=False), "right": arm(*RIGHT, acting=False)}
    summary = summarise(keypoint_scores(right_idle, demo))
    assert summary["ap_50"] == 50.0 and summary["kp_mse_px"] == 0.0


def test_the_quantile_is_the_empirical_cdf_at_the_demonstrated_score():
    scores = np.arange(100, dtype=float).reshape(10, 10)
    assert ecdf_at(scores, (9, 9)) == 1.0  # the argmax: 100 %
    assert ecdf_at(scores, (0, 0)) == 0.01  # the minimum: only itself
    assert ecdf_at(np.ones((10, 10)), (3, 4)) == 1.0  # ties count as at or below


def test_a_pick_scored_over_points_reads_the_nearest_candidate():
    """Deng et al.'s pick (a score per sampled point): the candidate nearest the
    demonstrated pixel is the one whose score is ranked."""
    candidates = np.array([[10.0, 10.0], [30.0, 30.0], [50.0, 50.0]])
    pick = HeadMap((30.5, 30.5), np.array([0.1, 0.9, 0.5]), candidates)
    place = HeadMap((40.5, 40.5), peaked(40.5, 40.5))
    demo = truth(right=((31.0, 29.0), (40.5, 40.5)))
    (p, q) = keypoint_scores({"right": ArmPrediction(True, pick, place)}, demo)
    assert p.quantile == 1.0 and q.quantile == 1.0
    demo = truth(right=((11.0, 12.0), (40.5, 40.5)))
    assert keypoint_scores({"right": ArmPrediction(True, pick, place)},
                           demo)[0].quantile == pytest.approx(1 / 3)


def test_a_one_arm_model_has_two_keypoints_and_bad_arms_are_refused():
    scores = keypoint_scores({"right": arm(*RIGHT)}, truth(right=RIGHT))
    assert [s.key for s in scores] == ["right_pick", "right_place"]
    assert summarise([])["ap_5"] is None and summarise([])["quantile"] is None
    with pytest.raises(ValueError, match="valid arms: left, right") as error:
        keypoint_scores({"middle": arm(*RIGHT)}, truth(right=RIGHT))
    assert "\n" not in str(error.value)


@pytest.mark.parametrize(("name", "changes"), [("bifold", {}), ("bifold", {"arms": "both"}),
                                               ("deng", {}), ("deng", {"arms": 2})])
def test_a_policys_predictions_read_out_as_it_acts(name, changes):
    """LearnedPolicy.predictions on tiny untrained models (one and two arms): per
    observation, the acting arms and their pixels are those act_batch gives, over more
    observations than one pass holds; a method without maps is refused in one line."""
    from dataclasses import asdict

    pytest.importorskip("torch")
    pytest.importorskip("transformers")
    if name == "deng":
        pytest.importorskip("torch_geometric")
    from baselines.common.policy import PASS_BATCH
    from baselines.common.synthetic import observations
    from harness.methods.registry import get_method

    method = get_method(name)
    policy = method.build({**asdict(method.presets["tiny"]), **changes}, seed=0)
    obs = observations(PASS_BATCH + 1, seed=2)
    for prediction, action in zip(policy.predictions(obs), policy.act_batch(obs),
                                  strict=True):
        assert {a for a, p in prediction.items() if p.acting} == set(action.arms())
        for arm, pp in action.arms().items():
            assert (prediction[arm].pick.pixel, prediction[arm].place.pixel) == (pp.pick,
                                                                                 pp.place)
    cliport = get_method("cliport")
    with pytest.raises(ValueError, match="gives no maps to score") as error:
        cliport.build(asdict(cliport.presets["tiny"]), seed=0).predictions(obs[:1])
    assert "\n" not in str(error.value)
