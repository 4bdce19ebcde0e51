from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from signhunter.detect.data import FrameSample, View, build_samples, target_offsets, view_tensors
from signhunter.detect.split import split_segments
from signhunter.geo import offset_to_position


def _ann(cam_lat, cam_lon, heading, lat, lon):
    return pd.DataFrame(
        {
            "camera_lat": [cam_lat],
            "camera_lon": [cam_lon],
            "camera_heading": [heading],
            "lat": [lat],
            "lon": [lon],
        }
    )


def test_offset_targets_come_from_the_frames_camera_pose():
    # heading 0 (north): a sign 10 m north is straight ahead; 10 m east is 10 m to the RIGHT
    north = 44.0 + np.degrees(10.0 / 6378137.0)
    east = -73.0 + np.degrees(10.0 / (6378137.0 * np.cos(np.radians(44.0))))
    assert np.allclose(
        target_offsets(_ann(44.0, -73.0, 0.0, north, -73.0)), [[10.0, 0.0]], atol=1e-6
    )
    assert np.allclose(
        target_offsets(_ann(44.0, -73.0, 0.0, 44.0, east)), [[0.0, -10.0]], atol=1e-6
    )
    # heading 90 (east): the sign to the east is now ahead
    assert np.allclose(
        target_offsets(_ann(44.0, -73.0, 90.0, 44.0, east)), [[10.0, 0.0]], atol=1e-6
    )


def _sample():
    return FrameSample(
        "s",
        "a.jpg",
        "a.jpg",
        100,
        60,
        boxes=np.array([[10, 20, 30, 40], [70, 5, 90, 25]], np.float32),
        labels=np.array([0, 1]),
        offsets=np.array([[12, 3], [20, -4]], np.float32),
    )


def test_a_crop_keeps_its_boxes_and_says_where_it_was_cut():
    image = np.zeros((60, 100, 3), np.uint8)
    img, t = view_tensors(_sample(), View(0, 60, 0, 40, 40, False, 0), image)
    assert img.shape == (5, 40, 40)
    assert t["boxes"].tolist() == [[10.0, 5.0, 30.0, 25.0]]  # the first box is outside
    assert t["offsets"].tolist() == [[20.0, -4.0]]
    # x channel: pixel centre 60.5 of a 100 px frame
    assert float(img[3, 0, 0]) == pytest.approx(60.5 / 100 * 2 - 1)


def test_a_mirrored_view_mirrors_boxes_left_and_the_coordinates():
    image = np.random.default_rng(0).integers(0, 255, (60, 100, 3), dtype=np.uint8)
    plain, tp = view_tensors(_sample(), View(0, 0, 0, 100, 60, False, 0), image)
    flip, tf = view_tensors(_sample(), View(0, 0, 0, 100, 60, True, 0), image)
    assert torch.equal(flip[:3], plain[:3].flip(-1))
    assert tf["boxes"].tolist() == [[70.0, 20.0, 90.0, 40.0], [10.0, 5.0, 30.0, 25.0]]
    assert tf["offsets"].tolist() == [[12.0, -3.0], [20.0, 4.0]]  # forward kept, left negated
    # the coordinate channels are the mirrored frame's: a sign's new place reads as such
    assert torch.equal(flip[3:], plain[3:])
    # a crop on the right of a mirrored frame sits on the left of it
    crop, _ = view_tensors(_sample(), View(0, 60, 0, 40, 40, True, 0), image)
    assert float(crop[3, 0, 0]) == pytest.approx(0.5 / 100 * 2 - 1)


def test_samples_drop_unknown_labels_and_keep_frames_without_signs(world):
    _, survey = world
    samples, dropped = build_samples(
        survey.frames, survey.annotations, survey.roots, ("R1-1", "W1-1")
    )
    assert len(samples) == len(survey.frames)
    assert dropped == int((survey.annotations["label"] == "D3-1").sum()) > 0
    assert sum(len(s.labels) for s in samples) == len(survey.annotations) - dropped


def test_the_split_is_by_geography_never_by_image():
    rows = []
    for seg, (lat0, lon0) in {
        "a": (44.0, -73.0),
        "b": (44.1, -73.0),
        "a-next-year": (44.0, -73.0),
        "c": (44.2, -73.0),
    }.items():
        for f in range(10):
            lat, lon = offset_to_position(lat0, lon0, 0.0, 8.0 * f, 0.0)
            rows.append(
                {"segment": seg, "frame": f, "camera_lat": float(lat), "camera_lon": float(lon)}
            )
    frames = pd.DataFrame(rows)
    for seed in range(6):
        train, test = split_segments(frames, 0.3, 50.0, seed)
        assert sorted(train + test) == ["a", "a-next-year", "b", "c"] and test and train
        # the same road in two years sits on one side
        assert ("a" in test) == ("a-next-year" in test)
