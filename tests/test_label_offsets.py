"""Logit adjustment of the constrained choice: the offset that reaches a recall, and its file."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from covlm_mj.vlm.backends.label_offsets import (
    CHOICE_FILE,
    load_label_offsets,
    offset_for_recall,
    save_label_offsets,
)
from covlm_mj.vlm.meta_actions import MetaAction


def _scores(slow_gaps: list[float]) -> np.ndarray:
    """Moments whose best other label (FAST, 0.0) beats SLOW by each gap."""
    rows = np.full((len(slow_gaps), 5), -9.0)
    rows[:, MetaAction.FAST] = 0.0
    rows[:, MetaAction.SLOW] = -np.asarray(slow_gaps)
    return rows


def test_the_smallest_offset_that_reaches_the_target():
    scores = _scores([0.0, 0.5, 2.0, 1.0])  # the first is a tie: argmax takes SLOW (index 0) already
    is_slow = np.array([True, True, True, True])
    assert offset_for_recall(scores, is_slow, MetaAction.SLOW, 1) == 0.0
    assert offset_for_recall(scores, is_slow, MetaAction.SLOW, 2) == 0.5
    assert offset_for_recall(scores, is_slow, MetaAction.SLOW, 3) == 1.0
    assert offset_for_recall(scores, is_slow, MetaAction.SLOW, 5) == math.inf  # only 4 SLOW moments
    b = offset_for_recall(scores, is_slow, MetaAction.SLOW, 3)
    chosen = np.argmax(scores + b * np.eye(5)[MetaAction.SLOW], axis=1)
    assert (chosen == MetaAction.SLOW).sum() == 3
    fell_back = np.vstack([scores, np.full((1, 5), -np.inf)])  # a query that fell back has no scores
    assert offset_for_recall(fell_back, np.ones(5, bool), MetaAction.SLOW, 5) == math.inf
    # only the oracle's SLOW moments count towards the recall
    assert offset_for_recall(scores, np.array([False, True, False, True]), MetaAction.SLOW, 2) == 1.0


def test_a_label_after_others_must_beat_them_strictly():
    rows = np.full((1, 5), -9.0)
    rows[0, MetaAction.SLOW] = 0.0
    rows[0, MetaAction.IDLE] = -1.0
    b = offset_for_recall(rows, np.array([True]), MetaAction.IDLE, 1)
    assert b >= 1.0 and np.argmax(rows[0] + b * np.eye(5)[MetaAction.IDLE]) == MetaAction.IDLE


def test_offsets_file_round_trip_and_bad_files(tmp_path):
    assert not load_label_offsets(tmp_path).any()  # no file: no adjustment
    assert not load_label_offsets("OpenGVLab/InternVL2-1B").any()  # a Hub id
    save_label_offsets(tmp_path, {"SLOW": 1.25}, note="chosen on a validation town")
    offsets = load_label_offsets(tmp_path)
    assert offsets[MetaAction.SLOW] == 1.25 and offsets.sum() == 1.25
    (tmp_path / CHOICE_FILE).write_text(json.dumps({"label_offsets": {"BRAKE": 1.0}}))
    with pytest.raises(ValueError, match="unknown label 'BRAKE' in label_offsets; allowed: SLOW, FAST"):
        load_label_offsets(tmp_path)
    (tmp_path / CHOICE_FILE).write_text('{"label_offsets": {"SLOW": NaN}}')
    with pytest.raises(ValueError, match=r"label_offsets\['SLOW'\] = nan is not a finite number"):
        load_label_offsets(tmp_path)
    (tmp_path / CHOICE_FILE).write_text("{")
    with pytest.raises(ValueError, match="no readable 'label_offsets'"):
        load_label_offsets(tmp_path)
