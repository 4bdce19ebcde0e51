"""Tracks continued by low detections (``track --high-score``): the ``low`` column."""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.condense.config import CondenseConfig
from signhunter.condense.stage import condense, summary_note

NONE = CondenseConfig(sign_filter="none")


def test_low_rows_place_no_sign(make_track):
    # three cameras see the sign at (5, 40); the third detection is low and its range read
    # 30 % long, which would pull the position 2 m or more off
    high = make_track([(0, 0), (0, 10)], (5.0, 40.0), track_id=1, scores=[0.8, 0.9])
    low = make_track([(0, 20)], (5.0, 40.0), track_id=1, scores=[0.3], range_scale=1.3)
    low = low.assign(detection_id=2, frame=np.int32(2))
    both = pd.concat([high, low], ignore_index=True).assign(low=[False, False, True])
    got, ref = condense(both, NONE), condense(high, NONE)
    pd.testing.assert_frame_equal(got.table, ref.table)
    assert got.summary.low == 1 and ref.summary.low == 0
    assert got.summary.detections == 3  # the table's rows, as read
    assert "1 low detection(s) set aside" in summary_note(got.summary)
    # without the column the third row counts: another position, three detections
    plain = condense(pd.concat([high, low], ignore_index=True), NONE).table
    assert plain["n_detections"].iloc[0] == 3 and plain["lat"].iloc[0] != ref.table["lat"].iloc[0]


def test_a_track_of_low_rows_alone_is_no_sign(make_track):
    a = make_track([(0, 0), (0, 10)], (5.0, 40.0), track_id=1)
    b = make_track([(0, 0)], (-6.0, 80.0), track_id=2, first_detection_id=2)
    t = pd.concat([a, b], ignore_index=True).assign(low=[False, False, True])
    assert list(condense(t, NONE).table["sign_id"]) == [1]
    assert condense(b.assign(low=True), NONE).table.empty
