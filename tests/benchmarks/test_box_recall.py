"""benchmarks.box_recall: which annotated boxes the detector found, per class and by size."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest
from arts_builders import sign, write_arts_frame

from benchmarks.box_recall import boxes_found, by_class, by_height, detection_figures, main
from signhunter.track.mot import truth_sign_ids


def _annotations():
    # frame 0: a 40 px stop sign and a 12 px plate; frame 1: the stop sign again (120 px) and an
    # ignore region; all in seg_000
    return pd.DataFrame(
        {
            "segment": ["seg_000"] * 4,
            "frame": [0, 0, 1, 1],
            "sign_id": ["stop", "plate", "stop", "far"],
            "label": ["R1-1", "D3-1", "R1-1", "W1-1"],
            "x1": [100.0, 300.0, 100.0, 500.0],
            "y1": [100.0, 100.0, 100.0, 100.0],
            "x2": [140.0, 340.0, 220.0, 510.0],
            "y2": [140.0, 112.0, 220.0, 110.0],
            "ignore": [False, False, False, True],
        }
    )


def _detections():
    # the 40 px stop sign exactly; the plate shifted by half its width (IoU 1/3: not found);
    # frame 1: a box on the ignore region only
    return pd.DataFrame(
        {
            "segment": ["seg_000"] * 3,
            "frame": [0, 0, 1],
            "x1": [100.0, 320.0, 500.0],
            "y1": [100.0, 100.0, 100.0],
            "x2": [140.0, 360.0, 510.0],
            "y2": [140.0, 112.0, 110.0],
        }
    )


def _boxes():
    detections, annotations = _detections(), _annotations()
    return boxes_found(detections, annotations, truth_sign_ids(detections, annotations))


def test_a_box_is_found_by_an_overlap_of_one_half_and_ignore_regions_are_left_out():
    boxes = _boxes()
    assert boxes["label"].tolist() == ["R1-1", "D3-1", "R1-1"]
    assert boxes["found"].tolist() == [True, False, False]
    assert boxes["height"].tolist() == [40.0, 12.0, 120.0]


def test_recall_by_height_and_by_class_with_the_training_counts():
    boxes = _boxes()
    heights = by_height(boxes)
    # one box in each of (0, 15], (30, 50] and (100, inf]: recalls 0, 1, 0
    assert [str(b) for b in heights.index] == ["(0.0, 15.0]", "(30.0, 50.0]", "(100.0, inf]"]
    assert heights["boxes"].tolist() == [1, 1, 1]
    assert heights["recall"].tolist() == [0.0, 1.0, 0.0]
    classes = by_class(boxes, 30.0, pd.Series({"R1-1": 7}))
    # the plate is under 30 px; the stop sign found once of twice, trained on 7 boxes
    assert classes.index.tolist() == ["R1-1"]
    assert classes.loc["R1-1"].tolist() == [1 / 2, 2, 7]


def test_the_cli_writes_both_tables_and_names_a_bad_table(tmp_path, capsys):
    world = tmp_path / "world"
    plate = sign("0_D1-1_44.1_-73.2", "D1-1", (2, 3, 20, 30), 44.1, -73.2, "Right", True)
    write_arts_frame(world / "seg_000", "000000", objects=[plate])
    dets = tmp_path / "dets.parquet"
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"not parquet")
    assert main([str(bad), str(world)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bad}: ") and err.count("\n") == 1
    from signhunter.tables import empty_frame, write_table

    write_table(empty_frame("detections"), dets, "detections", {})  # the detector found nothing
    out = tmp_path / "recall.json"
    assert main([str(dets), str(world), "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["recall"] == 0.0 and report["boxes"] == 1
    assert report["by_class"] == {}  # the one box is 27 px tall, under the class table's 30


def test_detections_on_and_off_the_boxes_and_the_gps_error_of_those_on_one():
    from signhunter.geo import HAVERSINE_R

    annotations = _annotations().assign(lat=44.0, lon=-73.0)
    detections = _detections().assign(lat=[44.0001, 44.0, 44.0], lon=-73.0)
    ids = truth_sign_ids(detections, annotations)
    f = detection_figures(detections, annotations, ids)
    # the stop sign's box is matched, 0.0001 degrees of latitude north of its sign; the plate's
    # shifted box is off every box; the box on the ignore region counts as on one (not false)
    assert (f["true"], f["false"]) == (2, 1)
    north = HAVERSINE_R * math.radians(0.0001)
    assert f["gps_mean_m"] == pytest.approx(north / 2, rel=1e-6)  # 0 m for the ignore region's
    assert f["gps_p90_m"] == pytest.approx(0.9 * north, rel=1e-6)  # linear between 0 and north
    assert (
        detection_figures(detections.drop(columns=["lat", "lon"]), annotations, ids)["gps_mean_m"]
        is None
    )
