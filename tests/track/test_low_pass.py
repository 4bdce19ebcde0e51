"""The low detections' second pairing (TrackConfig.high_score), on hand-built geometry.

Geometric tracker, stitching off: a pair's cost is its distance over 25 m (the same class,
no side flip), so a detection of the same place costs 0 and one 15 m off costs 15 / 25 = 0.6.
"""

from __future__ import annotations

import pytest
from track_helpers import det_row, frame_table

from signhunter.errors import ConfigError
from signhunter.track.config import TrackConfig
from signhunter.track.stage import track


def geometric(**kw):
    return TrackConfig(method="geometric", stitch_radius_m=0.0, **kw)


def scored(row, score):
    return row | {"score": score}


def sign_a(frame, det_id, score=0.9, north=40.0):
    """Sign A, 5 m right of the road at ``north``; the camera drives 8 m a frame."""
    return scored(det_row(det_id, frame, 8.0 * frame, 5.0, north), score)


def test_low_detection_bridges_a_track_and_starts_none():
    rows = [
        sign_a(0, 0),
        scored(det_row(1, 0, 0.0, -20.0, 80.0, "W1-1"), 0.3),  # a low false box, alone
        sign_a(1, 2, score=0.4),  # A, low
        sign_a(2, 3),
    ]
    # the paper's consecutive-frame tracker, every detection high: the low box is a track
    out = track(frame_table(rows), geometric(max_gap=0)).table
    assert out["track_id"].nunique() == 2 and len(out) == 4
    result = track(frame_table(rows), geometric(max_gap=0, high_score=0.5))
    out, summary = result.table, result.summary
    assert list(out["detection_id"]) == [0, 2, 3]  # the lone low box is left out ...
    assert list(out["track_id"]) == [0, 0, 0]  # ... and A's low box joins frames 0 and 2
    assert summary.low_unpaired == 1 and summary.tracks == 1 and summary.detections == 3
    assert list(out["low"]) == [False, True, False]  # condense places the sign by the high
    assert "low" not in track(frame_table(rows), geometric()).table.columns
    stitched = track(frame_table(rows), TrackConfig(method="geometric", max_gap=0, high_score=0.5))
    assert list(stitched.table["track_id"]) == [0, 0, 0]  # stitching reads the kept rows
    # without its low box, A's track breaks in two at max_gap 0
    no_low = [r for r in rows if r["detection_id"] in (0, 3)]
    assert list(track(frame_table(no_low), geometric(max_gap=0)).table["track_id"]) == [0, 1]


def test_track_start_carried_back_through_low_detections():
    # A approached: low at frames 0 and 1, high from frame 2; a low box of another sign at
    # frame 1, 20 m off (cost 20 / 25 = 0.8 > 0.7), is left out
    rows = [
        sign_a(0, 0, score=0.35),
        sign_a(1, 1, score=0.4),
        scored(det_row(2, 1, 8.0, 5.0, 60.0), 0.4),
        sign_a(2, 3),
        sign_a(3, 4),
    ]
    result = track(frame_table(rows), geometric(high_score=0.5))
    assert list(result.table["detection_id"]) == [0, 1, 3, 4]
    assert list(result.table["track_id"]) == [0, 0, 0, 0]
    assert result.summary.low_unpaired == 1
    forward = track(frame_table(rows), geometric(high_score=0.5, low_backward=False))
    assert list(forward.table["detection_id"]) == [3, 4] and forward.summary.low_unpaired == 3
    # without frame 1's box of A, frame 0's is two frames before the first high one: one
    # missed frame, which max_gap 1 allows and max_gap 0 does not
    gap = frame_table([r for r in rows if r["detection_id"] != 1])
    assert list(track(gap, geometric(high_score=0.5, max_gap=1)).table["detection_id"]) == [0, 3, 4]
    assert list(track(gap, geometric(high_score=0.5, max_gap=0)).table["detection_id"]) == [3, 4]


def test_high_detection_is_paired_first():
    # frame 1 holds A twice: a high box 1 m off and a low box on the spot (cost 0.04 vs 0).
    # The high one takes the track in the first pairing; no track waits for the low one.
    rows = [
        sign_a(0, 0),
        scored(det_row(1, 1, 8.0, 6.0, 40.0), 0.9),
        sign_a(1, 2, score=0.45),
    ]
    result = track(frame_table(rows), geometric(high_score=0.5))
    assert list(result.table["detection_id"]) == [0, 1]
    assert list(result.table["track_id"]) == [0, 0]
    assert result.summary.low_unpaired == 1


def test_low_pairing_has_its_own_cutoff():
    rows = [sign_a(0, 0), sign_a(1, 1, score=0.3, north=55.0)]  # 15 m off: cost 0.6
    joined = track(frame_table(rows), geometric(high_score=0.5, low_cutoff=0.7)).table
    assert list(joined["track_id"]) == [0, 0]
    result = track(frame_table(rows), geometric(high_score=0.5, low_cutoff=0.5))
    assert list(result.table["detection_id"]) == [0] and result.summary.low_unpaired == 1


def test_two_stage_tables_are_cut_on_det_times_sign_score():
    # det_score 0.9 x sign_score 0.5 = 0.45 < 0.5: low, though its score column says 0.9
    rows = [sign_a(0, 0) | {"det_score": 0.9, "sign_score": 0.9}]
    rows.append(
        scored(det_row(1, 0, 0.0, -20.0, 80.0), 0.9) | {"det_score": 0.9, "sign_score": 0.5}
    )
    result = track(frame_table(rows), geometric(high_score=0.5))
    assert list(result.table["detection_id"]) == [0] and result.summary.low_unpaired == 1
    assert result.metadata["track"]["high_score"] == 0.5


def test_off_by_default_and_checked():
    assert TrackConfig().high_score == 0.0
    with pytest.raises(ConfigError, match="high_score"):
        TrackConfig(high_score=1.5)
    with pytest.raises(ConfigError, match="low_cutoff"):
        TrackConfig(low_cutoff=-0.1)


def test_a_low_detection_follows_its_piece_when_pieces_are_stitched():
    # A high at frames 0 and 1, lost for three frames (max_gap 2), high again at 5 and low at
    # 6: the two pieces are stitched (same place and label, gap 4 <= 10) by their high boxes
    rows = [sign_a(0, 0), sign_a(1, 1), sign_a(5, 2), sign_a(6, 3, score=0.4)]
    config = TrackConfig(method="geometric", high_score=0.5)
    result = track(frame_table(rows), config)
    assert list(result.table["track_id"]) == [0, 0, 0, 0] and result.summary.stitched == 1
    apart = track(frame_table(rows), geometric(high_score=0.5)).table  # no stitching
    assert list(apart["track_id"]) == [0, 0, 1, 1]
