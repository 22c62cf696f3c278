"""The three success rates, each checked on hand-made records, and the mask IoU."""

from __future__ import annotations

import numpy as np
import pytest

from harness.protocol.metrics import mask_iou, summarise_split


def _step(method: bool, success: bool, iou: float | None = 0.9) -> dict:
    return {"method_acts": method, "success": success, "error_m": 0.001 if success else 0.05,
            "mask_iou": iou}


def test_the_issue_example_four_steps_whose_only_method_step_fails():
    record = {"status": "ok", "steps": [_step(False, True), _step(True, False),
                                        _step(False, True), _step(False, True)]}
    stats = summarise_split([record])
    assert stats["success_rate"] == 0.75  # the paper's: oracle steps count
    assert stats["method_step_success_rate"] == 0.0
    assert stats["episode_success_rate"] == 0.0


def test_rates_over_several_episodes():
    records = [
        {"status": "ok", "steps": [_step(True, True), _step(True, True)]},
        {"status": "ok", "steps": [_step(True, True), _step(True, False), _step(False, True)]},
        {"status": "diverged", "steps": [_step(True, False, None), _step(False, False, None)]},
        {"status": "reference_diverged", "steps": []},  # not scored at all
    ]
    stats = summarise_split(records)
    assert (stats["episodes"], stats["scored_episodes"]) == (4, 3)
    assert (stats["steps"], stats["method_steps"]) == (7, 5)
    assert stats["success_rate"] == pytest.approx(4 / 7)
    assert stats["method_step_success_rate"] == pytest.approx(3 / 5)
    assert stats["episode_success_rate"] == pytest.approx(1 / 3)
    assert stats["mask_iou"] == pytest.approx(0.9)  # steps without a value are left out
    assert stats["diverged_episodes"] == 1 and stats["reference_diverged_episodes"] == 1


def test_a_split_with_nothing_scored_has_no_rates_rather_than_zero():
    stats = summarise_split([{"status": "reference_diverged", "steps": []}])
    assert stats["success_rate"] is None and stats["episode_success_rate"] is None


def test_mask_iou():
    a = np.zeros((4, 4), bool)
    b = np.zeros((4, 4), bool)
    a[:2] = True
    b[1:3] = True
    assert mask_iou(a, b) == pytest.approx(4 / 12)
    assert mask_iou(a, a) == 1.0
    assert mask_iou(np.zeros((2, 2), bool), np.zeros((2, 2), bool)) == 1.0
    with pytest.raises(ValueError, match="shape"):
        mask_iou(a, np.zeros((3, 3), bool))
