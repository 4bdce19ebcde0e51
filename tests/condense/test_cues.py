"""The confidence model's cues that read the crop classifier, the catalogue and neighbours."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from signhunter.condense.config import CondenseConfig
from signhunter.condense.cues import (
    NEAREST_CAP_M,
    aspect_mismatch,
    sign_features,
    stronger_alike_m,
)
from signhunter.condense.stage import condense_all
from signhunter.geo import local_en_inverse

LAT0, LON0 = 44.1679, -73.2520


def _signs(rows) -> pd.DataFrame:
    """Signs of one segment from ``(label, east_m, north_m, n_detections, score)``."""
    label, east, north, n, score = zip(*rows, strict=True)
    lat, lon = local_en_inverse(LAT0, LON0, np.array(east), np.array(north))
    return pd.DataFrame(
        {
            "segment": "seg",
            "label": list(label),
            "lat": lat,
            "lon": lon,
            "n_detections": list(n),
            "score": list(score),
        }
    )


def test_stronger_alike_reads_only_stronger_signs_of_a_look_alike_label():
    signs = _signs(
        [
            ("D10-2", 0.0, 0.0, 4, 0.6),  # the strongest mile marker
            ("D10-3", 6.0, 0.0, 2, 0.6),  # alike (one series, shape, colours): 6 m to the first
            ("D10-2", 0.0, 9.0, 2, 0.7),  # as many detections as the second, higher score
            ("R1-1", 1.0, 0.0, 9, 0.9),  # stronger than all, but no look-alike of them
            ("R1-1", 1.0, 40.0, 1, 0.2),  # 40 m north of the other STOP sign
        ]
    )
    got = stronger_alike_m(signs)
    # sign 0: no stronger alike sign; 1: sign 0 at 6 m and sign 2 (0.7 > 0.6) at hypot(6, 9);
    # 2: sign 0 at 9 m; 3: none; 4: sign 3 at 40 m
    assert got == pytest.approx([NEAREST_CAP_M, 6.0, 9.0, NEAREST_CAP_M, 40.0], abs=0.05)


def test_signs_of_other_segments_are_never_neighbours():
    signs = _signs([("R1-1", 0.0, 0.0, 3, 0.9), ("R1-1", 2.0, 0.0, 1, 0.5)])
    signs.loc[1, "segment"] = "other"
    assert stronger_alike_m(signs).tolist() == [NEAREST_CAP_M, NEAREST_CAP_M]


def test_aspect_mismatch_is_the_log_ratio_to_the_catalogue():
    # R2-130 (speed limit) is 24 x 30 in: aspect 0.8; D3-1 (street name) 36 x 8 in: 4.5
    got = aspect_mismatch(
        np.array([0.8, 1.6, 1.5, 2.0]), pd.Series(["R2-130", "R2-130", "D3-1", "gtsdb-40"])
    )
    # a label the catalogue does not know is not read (NaN: the model's mean)
    assert got[:3] == pytest.approx([0.0, math.log(2.0), math.log(4.5 / 1.5)])
    assert np.isnan(got[3])


def test_classifier_scores_are_averaged_over_the_track(make_track):
    a = make_track([(0, 0), (0, 10)], (5.0, 40.0), track_id=1, scores=[0.5, 0.7])
    a["class_score"] = [0.9, 0.5]
    a["sign_score"] = [0.98, 0.5]
    a["x2"] = [124.0, 128.0]  # boxes 24 and 28 px wide, 20 tall: aspects 1.2 and 1.4
    a["label"] = "R2-130"
    stitched, signs = condense_all(a, CondenseConfig(sign_filter="none"))
    f = sign_features(stitched, signs).iloc[0]
    assert f["mean_class_score"] == pytest.approx((0.9 + 0.5) / 2)
    assert f["mean_sign_score"] == pytest.approx((0.98 + 0.5) / 2)
    assert f["aspect_mismatch"] == pytest.approx(math.log(1.3 / 0.8), rel=1e-5)


def test_classifier_scores_that_are_missing_are_left_out(make_track):
    a = make_track([(0, 0), (0, 10)], (5.0, 40.0), track_id=1, scores=[0.5, 0.7])
    b = make_track([(0, 300)], (5.0, 340.0), track_id=2, first_detection_id=2)
    t = pd.concat([a, b], ignore_index=True)
    t["class_score"] = [0.9, np.nan, np.nan]  # track 2 has none
    t["sign_score"] = [np.nan, 0.5, np.inf]
    stitched, signs = condense_all(t, CondenseConfig(sign_filter="none"))
    f = sign_features(stitched, signs).set_index(signs["sign_id"])
    assert f.loc[1, "mean_class_score"] == pytest.approx(0.9)  # the mean of those it has
    assert f.loc[1, "mean_sign_score"] == pytest.approx(0.5)
    assert np.isnan(f.loc[2, "mean_class_score"]) and np.isnan(f.loc[2, "mean_sign_score"])


def test_the_condense_note_names_what_was_set_aside():
    from signhunter.condense.stage import CondenseSummary, summary_note

    base = dict(method="weighted", detections=9, tracks=5, signs=5, sign_filter="confidence")
    assert summary_note(CondenseSummary(**base, dropped=0)) == ""
    s = CondenseSummary(
        **base, dropped=2, fallbacks={"parallel": 1}, unread_cues={"mean_sign_score": 5}
    )
    assert summary_note(s) == (
        "; 1 fell back to weighted (1 parallel); 2 of 5 dropped by the confidence filter"
        "; confidence cues not read, counted as their mean: mean_sign_score for 5 of 5"
    )


def test_engines_sum_the_cues_not_read_over_segments():
    from signhunter.condense.config import CondenseConfig
    from signhunter.condense.stage import CondenseSummary
    from signhunter.engines.segment_work import merge_signs
    from signhunter.stages import StageResult

    def result(n, unread):
        s = CondenseSummary("weighted", 3, n, n, 0, "confidence", unread_cues=unread)
        return StageResult("condense", pd.DataFrame({"sign_id": range(n)}), s, {})

    _, summary = merge_signs(
        [
            result(2, {"mean_class_score": 2}),
            result(3, {"mean_class_score": 1, "aspect_mismatch": 1}),
        ],
        CondenseConfig(),
    )
    assert summary.unread_cues == {"mean_class_score": 2 + 1, "aspect_mismatch": 1}
    assert summary.signs == 2 + 3
