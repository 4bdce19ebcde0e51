from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from track_helpers import det_row, frame_table

from signhunter.errors import InputError
from signhunter.track.noise import NoiseModel, apply_noise, default_noise, measure_noise


def ann_row(frame, east, north, label, box, sign_id):
    d = det_row(0, frame, 0.0, east, north, label, box)
    for c in ("detection_id", "score", "forward_m", "left_m"):
        d.pop(c)
    d.update(width=1920, height=1080, sign_id=sign_id, side="right", assembly=False)
    return d


def tables():
    ann = pd.DataFrame(
        [
            ann_row(0, 5.0, 40.0, "R1-1", (100, 100, 200, 200), "a"),
            ann_row(1, 5.0, 40.0, "R1-1", (100, 100, 200, 200), "b"),  # two obvious matches
            ann_row(2, 0.0, 20.0, "W1-1", (0, 0, 100, 100), "c"),
        ]
    )
    det = frame_table(
        [
            det_row(0, 0, 0.0, 4.0, 42.0, "R1-1", (102, 101, 202, 201)),
            det_row(1, 1, 0.0, 5.0, 40.0, "R1-1", (100, 100, 200, 200)),
            det_row(2, 1, 0.0, 5.0, 40.0, "R1-1", (101, 100, 201, 200)),
            det_row(3, 2, 0.0, 0.0, 20.0, "D3-1", (0, 0, 100, 95)),
        ]
    )
    return ann, det


def test_measure_noise_known_errors_and_single_match_rule():
    ann, det = tables()
    noise = measure_noise(ann, det)
    assert noise.n_matched == 2 and noise.n_annotations == 3  # "b" has two IoU > 0.9 matches
    first, third = noise.error
    # camera at the origin heading north: forward = north, left = -east
    assert first[:2] == pytest.approx([42.0 - 40.0, -4.0 - -5.0], abs=1e-6)
    assert first[2:] == pytest.approx([2 / 100, 1 / 100, 0.0, 0.0], abs=1e-6)
    assert third[2:] == pytest.approx([0.0, -2.5 / 100, 0.0, 95 / 100 - 1], abs=1e-6)
    assert noise.range_m == pytest.approx([40.0, 20.0], abs=1e-6)
    assert noise.class_agreement == 0.5
    assert noise.confusion == {"R1-1": {"R1-1": 1}, "W1-1": {"D3-1": 1}}


def test_no_match_is_an_error():
    ann, det = tables()
    det = det.assign(x1=det["x1"] + 500, x2=det["x2"] + 500)
    with pytest.raises(InputError, match="IoU > 0.9"):
        measure_noise(ann, det)


def test_json_round_trip(tmp_path):
    ann, det = tables()
    noise = measure_noise(ann, det)
    noise.save(tmp_path / "noise.json")
    back = NoiseModel.load(tmp_path / "noise.json")
    assert back.error == pytest.approx(noise.error, abs=1e-5)
    assert back.confusion == noise.confusion and list(back.class_agree) == [True, False]
    (tmp_path / "bad.json").write_text('{"format_version": 7}')
    with pytest.raises(InputError, match="format"):
        NoiseModel.load(tmp_path / "bad.json")


def test_sampling_draws_from_the_range_bin():
    err = np.array([[1.0, 0, 0, 0, 0, 0], [2.0, 0, 0, 0, 0, 0]])
    noise = NoiseModel(
        np.array([15.0, 50.0]), err, np.array([True, False]), {"W1-1": {"D3-1": 3, "W1-1": 5}}
    )
    got, agree = noise.sample(np.random.default_rng(0), [45.0] * 20 + [12.0] * 20 + [5.0] * 40)
    assert (got[:20, 0] == 2.0).all() and not agree[:20].any()  # the 40-70 m bin
    assert (got[20:40, 0] == 1.0).all() and agree[20:40].all()  # the 10-20 m bin
    assert set(got[40:, 0]) == {1.0, 2.0}  # an empty bin draws from all records
    assert noise.wrong_label(np.random.default_rng(0), "W1-1", ["W1-1", "R1-1"]) == "D3-1"
    assert noise.wrong_label(np.random.default_rng(0), "R1-1", ["W1-1", "R1-1"]) == "W1-1"


def test_default_noise_matches_its_documented_parameters():
    noise = default_noise()
    assert noise.n_matched == 4000 and abs(noise.class_agreement - 0.97) < 0.01
    near = noise.range_m < 20
    # sd of the forward error at range r is 0.3 + 0.05 r
    expected = np.sqrt(np.mean((0.3 + 0.05 * noise.range_m[near]) ** 2))
    assert np.std(noise.error[near, 0]) == pytest.approx(expected, rel=0.15)


def test_apply_noise_makes_detections():
    ann, _ = tables()
    dets = apply_noise(ann, default_noise(), np.random.default_rng(1))
    from signhunter.tables import to_arrow

    to_arrow(dets, "detections")  # every declared column, finite
    assert list(dets["sign_id"]) == ["a", "b", "c"] and (dets["detection_id"] == [0, 1, 2]).all()
    again = apply_noise(ann, default_noise(), np.random.default_rng(1))
    assert (again["lat"] == dets["lat"]).all()  # seeded


def test_persistent_noise_keeps_a_signs_relative_error_across_frames():
    from signhunter.geo import offset_to_position
    from signhunter.track.features import to_camera_frame

    # one sign seen from cameras 50, 40, 30 and 20 m before it, straight north
    cams = [offset_to_position(44.0, -73.0, 0.0, -r, 0.0) for r in (50.0, 40.0, 30.0, 20.0)]
    ann = pd.DataFrame(
        {
            "segment": "s",
            "frame": np.arange(4, dtype=np.int32),
            "image": [f"{i}.jpg" for i in range(4)],
            "camera_lat": [c[0] for c in cams],
            "camera_lon": [c[1] for c in cams],
            "camera_heading": np.float32(0.0),
            "sign_id": "a",
            "label": "R1-1",
            "x1": 100.0,
            "y1": 100.0,
            "x2": 120.0,
            "y2": 120.0,
            "lat": 44.0,
            "lon": -73.0,
        }
    )
    # a model of one record: 10 % of the range forward, 5 % left, at 50 m
    one = NoiseModel(np.array([50.0]), np.array([[5.0, 2.5, 0, 0, 0, 0]]), np.array([True]))
    dets = apply_noise(ann, one, np.random.default_rng(0), persistent=1.0)
    fwd, left = dets["forward_m"].to_numpy(np.float64), dets["left_m"].to_numpy(np.float64)
    ranges, _ = to_camera_frame(
        ann["camera_lat"].to_numpy(), ann["camera_lon"].to_numpy(),
        ann["camera_heading"].to_numpy(np.float64), ann["lat"].to_numpy(), ann["lon"].to_numpy(),
    )  # fmt: skip
    # all persistent: the sign's own record, scaled to each frame's range (10 % and 5 %)
    np.testing.assert_allclose(fwd - ranges, 0.10 * ranges, atol=1e-4)
    np.testing.assert_allclose(left, 0.05 * ranges, atol=1e-4)
    # none persistent: the record's metres as they are, at every range
    fresh = apply_noise(ann, one, np.random.default_rng(0), persistent=0.0)
    np.testing.assert_allclose(fresh["forward_m"].to_numpy() - ranges, 5.0, atol=1e-4)
