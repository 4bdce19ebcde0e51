"""A detection pass at the sightings' lower cut, split into the detections and the sightings."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from signhunter.detect.config import DetectConfig
from signhunter.detect.sightings import (
    check_sightings_threshold,
    detect_config_for_sightings,
    split_sightings,
)
from signhunter.detect.stage import DetectSummary
from signhunter.errors import ConfigError
from signhunter.stages import StageResult


def pass_at_low_cut():
    # det_score x sign_score: 0.9 x 0.9 = 0.81, 0.6 x 0.5 = 0.30, 0.8 x 0.7 = 0.56, 0.2 x 1 = 0.2
    table = pd.DataFrame(
        {
            "detection_id": np.arange(4, dtype=np.int64),
            "frame": [0, 0, 1, 2],
            "det_score": [0.9, 0.6, 0.8, 0.2],
            "sign_score": [0.9, 0.5, 0.7, 1.0],
        }
    )
    meta = {"stage": "detect", "score_threshold": 0.1, "model": "m"}
    return StageResult("detect", table, DetectSummary(frames=3, detections=4), meta)


def test_the_detections_are_the_rows_at_the_cut_numbered_again():
    detections, sightings = split_sightings(pass_at_low_cut(), 0.5, 0.1)
    assert detections.table["frame"].tolist() == [0, 1]  # 0.81 and 0.56 reach 0.5
    assert detections.table["detection_id"].tolist() == [0, 1]
    assert detections.metadata["score_threshold"] == 0.5 and detections.summary.detections == 2
    assert "role" not in detections.metadata
    # the sightings are every row, as detected, marked as such
    assert sightings.table["detection_id"].tolist() == [0, 1, 2, 3]
    assert sightings.metadata == {**pass_at_low_cut().metadata, "role": "sightings"}
    assert sightings.summary.detections == 4


def test_each_table_keeps_the_rows_at_its_own_cut():
    detections, sightings = split_sightings(pass_at_low_cut(), 0.9, 0.25)
    assert detections.table.empty  # nothing reaches 0.9
    assert sightings.table["frame"].tolist() == [0, 0, 1]  # 0.81, 0.30, 0.56 reach 0.25
    assert sightings.table["detection_id"].tolist() == [0, 1, 2]
    assert sightings.metadata["score_threshold"] == 0.25


def test_the_pass_runs_at_the_lower_of_the_two_cuts():
    assert (
        detect_config_for_sightings(DetectConfig(score_threshold=0.5), 0.1).score_threshold == 0.1
    )
    # a detection cut under the sightings': the pass at the cut
    low = DetectConfig(score_threshold=0.05)
    assert detect_config_for_sightings(low, 0.1).score_threshold == 0.05


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, True, "0.1"])
def test_a_sightings_threshold_outside_zero_to_one_is_refused(bad):
    with pytest.raises(ConfigError, match=r"expected a number in \(0, 1\]"):
        check_sightings_threshold(bad)
