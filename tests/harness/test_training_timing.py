"""harness/protocol/timings.py: a training's sittings add up, so reusing a finished checkpoint never
overwrites how long the training took."""

from __future__ import annotations

import json

from harness.protocol.timings import TRAINING_TIMING, record_training_sitting


def test_sittings_add_up_and_an_old_single_figure_is_kept_as_the_first(tmp_path):
    # the format before sittings: one figure, which the next sitting used to overwrite
    (tmp_path / TRAINING_TIMING).write_text(json.dumps({"train_seconds": 2611.5,
                                                         "device": "cpu"}))
    record_training_sitting(tmp_path, 6.44, "cpu")
    timing = json.loads((tmp_path / TRAINING_TIMING).read_text())
    assert timing["sittings"] == [{"seconds": 2611.5, "device": "cpu"},
                                  {"seconds": 6.4, "device": "cpu"}]
    assert timing["train_seconds"] == 2617.9


def test_an_unreadable_file_starts_a_new_list(tmp_path):
    (tmp_path / TRAINING_TIMING).write_text("{torn")
    assert record_training_sitting(tmp_path, 3.0, "auto") == {
        "train_seconds": 3.0, "device": "auto", "sittings": [{"seconds": 3.0, "device": "auto"}]}
