"""Stitching broken tracks, and dropping doubtful single sightings."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from signhunter.condense.base import Track
from signhunter.condense.config import CondenseConfig
from signhunter.condense.inventory import InventoryParams
from signhunter.condense.stage import condense
from signhunter.condense.stitch import label_series, look_alike, piece_covariance, stitch_tracks
from signhunter.errors import ConfigError


def _frames(df, first):
    """Renumber a built track's frames to start at ``first`` (its images follow)."""
    df = df.copy()
    df["frame"] = df["frame"] + first
    df["image"] = [f"JPEGImages/{f:06d}.jpg" for f in df["frame"]]
    return df


@pytest.fixture
def broken(make_track):
    """Track 1 (frames 0-2) and track 5 (frames 4-5) see one sign at (5, 40); track 2 sees a
    sign 3 m away in frame 1 too, boxed below track 1's (a second sign, as on an assembly);
    track 3 has a label of another series; track 4 is a sign 30 m on."""
    cams = [(0, 0), (0, 7), (0, 14)]
    second = _frames(make_track(cams[1:2], (5.0, 43.0), track_id=2, first_detection_id=20), 1)
    second[["y1", "y2"]] = np.float32([130, 150])
    other = make_track(cams, (5.0, 40.5), track_id=3, labels=["W1-1"] * 3, first_detection_id=30)
    other[["x1", "x2"]] = np.float32([200, 220])  # beside track 1's boxes
    return pd.concat(
        [
            make_track(cams, (5.0, 40.0), track_id=1),
            _frames(make_track(cams[:2], (5.0, 41.0), track_id=5, first_detection_id=10), 4),
            second,
            other,
            make_track(cams, (5.0, 70.0), track_id=4, first_detection_id=40),
        ],
        ignore_index=True,
    )


def test_tracks_of_one_sign_that_never_share_a_frame_are_stitched(broken):
    out, joins = stitch_tracks(broken, CondenseConfig(stitch_radius_m=5.0))
    assert joins == 1
    ids = out.groupby("detection_id")["track_id"].first()
    assert set(ids[ids.index < 20]) == {1}  # track 5 joined track 1 (the smaller id)
    assert set(ids[(ids.index >= 20) & (ids.index < 30)]) == {2}  # shares frame 1 with 1
    assert set(ids[(ids.index >= 30) & (ids.index < 40)]) == {3}  # another series, beside
    assert set(ids[ids.index >= 40]) == {4}  # 30 m away
    signs = condense(broken, CondenseConfig(stitch_radius_m=5.0, sign_filter="none")).table
    assert sorted(signs["sign_id"]) == [1, 2, 3, 4]
    assert int(signs.set_index("sign_id").loc[1, "n_detections"]) == 3 + 2


def test_stitching_is_on_by_default_and_off_at_radius_zero(broken):
    assert CondenseConfig().stitch_radius_m == 8.0  # chosen on held-out data (results.md)
    assert stitch_tracks(broken, CondenseConfig())[1] == 1
    assert stitch_tracks(broken, CondenseConfig(stitch_radius_m=0.0))[1] == 0
    near = CondenseConfig(stitch_radius_m=0.5, stitch_gate=0.0)
    assert stitch_tracks(broken, near)[1] == 0  # 1 m apart
    assert len(condense(broken, CondenseConfig(stitch_radius_m=0.0, sign_filter="none")).table) == 5


def test_a_chain_is_refused_when_the_joined_tracks_would_share_a_frame(make_track):
    # 1 (frame 0) and 2 (frame 1) join first (closest); 3 (frame 1 too, boxed below 2) may
    # not join them
    a = make_track([(0, 0)], (5.0, 40.0), track_id=1)
    b = _frames(make_track([(0, 0)], (5.0, 40.5), track_id=2, first_detection_id=1), 1)
    c = _frames(make_track([(0, 0)], (5.0, 41.5), track_id=3, first_detection_id=2), 1)
    c[["y1", "y2"]] = np.float32([130, 150])  # below b's box: another sign
    out, joins = stitch_tracks(pd.concat([a, b, c]), CondenseConfig(stitch_radius_m=5.0))
    assert joins == 1 and sorted(out["track_id"]) == [1, 1, 3]


def test_labels_of_one_series_stitch_other_series_never(make_track):
    # D10-2 (frames 0-1) and D10-3 (frames 3-4), 1 m apart, never together: the mile marker's
    # digit misread, one sign; R3-2 and R3-4 look alike too (white squares); R1-1 (STOP, a red
    # octagon) and R1-2 (YIELD, a white triangle) are one series but never alike; D10-2 and
    # D3-1 are two series
    cams = [(0, 0), (0, 7)]

    def pair(first, second):
        a = make_track(cams, (5.0, 40.0), track_id=1, labels=[first] * 2)
        b = _frames(make_track(cams, (5.0, 41.0), track_id=2, labels=[second] * 2,
                               first_detection_id=10), 3)  # fmt: skip
        return pd.concat([a, b], ignore_index=True)

    assert stitch_tracks(pair("D10-2", "D10-3"), CondenseConfig())[1] == 1
    assert stitch_tracks(pair("R3-2", "R3-4"), CondenseConfig())[1] == 1
    assert stitch_tracks(pair("R1-1", "R1-2"), CondenseConfig())[1] == 0
    assert stitch_tracks(pair("D10-2", "D3-1"), CondenseConfig())[1] == 0
    assert stitch_tracks(pair("D10-2", "D10-3"), CondenseConfig(stitch_series=False))[1] == 0
    assert [label_series(x) for x in ("D10-2", "R2-125", "VD-062", "stop")] == [
        "D10",
        "R2",
        "VD",
        "stop",
    ]


def test_codes_the_catalogue_does_not_know_are_alike_by_series_alone():
    assert look_alike("XX-1") == look_alike("XX-2") == ("XX",)
    assert look_alike("D10-2") == look_alike("D10-3") != look_alike("D10-9")  # not catalogued


def test_every_track_of_a_group_must_be_alike_with_those_it_never_shares_a_frame_with(
    make_track,
):
    # R1-1 (frames 0-2) and W3-1 (frame 1, the same box): one sign boxed twice, joined. A
    # second W3-1 (frames 4-5, 1 m on) never shares a frame with the R1-1: not alike, so it
    # stays apart, though it is alike the first W3-1 (under --stitch-same-label too)
    cams = [(0, 0), (0, 7), (0, 14)]
    a = make_track(cams, (5.0, 40.0), track_id=1)
    b = _frames(make_track(cams[1:2], (5.0, 40.2), track_id=2, labels=["W3-1"],
                           first_detection_id=10), 1)  # fmt: skip
    c = _frames(make_track(cams[:2], (5.0, 41.0), track_id=3, labels=["W3-1"] * 2,
                           first_detection_id=20), 4)  # fmt: skip
    tracks = pd.concat([a, b, c], ignore_index=True)
    for cfg in (CondenseConfig(), CondenseConfig(stitch_series=False)):
        out, joins = stitch_tracks(tracks, cfg)
        assert joins == 1
        assert out.groupby("detection_id")["track_id"].first().tolist() == [1] * 4 + [3] * 2


def test_one_sign_boxed_twice_in_a_frame_is_stitched_whatever_its_labels(make_track):
    # track 2 shares frame 1 with track 1; its box there is track 1's shifted 4 px right:
    # IoU = 16 x 20 / (2 x 400 - 320) = 320 / 480 = 0.667 >= 0.5: one sign boxed twice,
    # though it reads W1-1. Shifted 10 px: 200 / 600 = 0.333 < 0.5: two signs. At 0: never.
    cams = [(0, 0), (0, 7), (0, 14)]
    a = make_track(cams, (5.0, 40.0), track_id=1)

    def twice(shift):
        b = _frames(make_track(cams[1:2], (5.0, 40.5), track_id=2, labels=["W1-1"],
                               first_detection_id=10), 1)  # fmt: skip
        b[["x1", "x2"]] = np.float32([100 + shift, 120 + shift])
        return pd.concat([a, b], ignore_index=True)

    assert stitch_tracks(twice(4), CondenseConfig())[1] == 1
    assert stitch_tracks(twice(10), CondenseConfig())[1] == 0
    assert stitch_tracks(twice(4), CondenseConfig(stitch_overlap_iou=0.0))[1] == 0
    assert stitch_tracks(twice(4), CondenseConfig(stitch_overlap_iou=0.7))[1] == 0


# the gate's ray model in round numbers: 10 % of the range along the ray, 0.01 rad across
RAYS = InventoryParams(range_rel_sigma=0.1, bearing_sigma_rad=0.01)


def _far_pieces(make_track, second_en, second_camera=(0.0, 0.0)):
    """Two one-detection pieces of a sign seen from afar: the camera at the origin, heading
    north, sees it 50 m ahead in frame 0; in frame 3 a camera at ``second_camera`` sees it at
    ``second_en``."""
    a = make_track([(0.0, 0.0)], None, offsets=[(50.0, 0.0)], track_id=1)
    ahead = (second_en[1] - second_camera[1], second_camera[0] - second_en[0])  # forward, left
    b = make_track([second_camera], None, offsets=[ahead], track_id=2, first_detection_id=1)
    b = _frames(b, 3)
    return pd.concat([a, b], ignore_index=True)


def test_a_piece_covariance_is_its_ray_model_without_the_camera_gps(make_track):
    # one detection 50 m straight ahead (north): along the ray (0.1 x 50)^2 = 25 m^2 north,
    # across it (0.01 x 50)^2 = 0.25 m^2 east; no spread, no GPS term (the pieces share it)
    track = Track.from_frame(1, "seg", make_track([(0.0, 0.0)], None, offsets=[(50.0, 0.0)]))
    lat, lon = float(track.lat[0]), float(track.lon[0])
    gps = InventoryParams(range_rel_sigma=0.1, bearing_sigma_rad=0.01, gps_sigma_m=4.0)
    cov = piece_covariance(track, lat, lon, CondenseConfig(), gps)
    np.testing.assert_allclose(cov, [[0.25, 0.0], [0.0, 25.0]], atol=1e-6)


def test_pieces_beyond_the_radius_join_when_they_agree_within_their_own_errors(make_track):
    # 50 m and 65 m ahead, 15 m apart along the line of sight (beyond the 8 m radius):
    # C_a = diag(0.5^2, 5^2), C_b = diag(0.65^2, 6.5^2), so d^2 = 15^2 / (25 + 42.25)
    # = 225 / 67.25 = 3.346: within the gate of 6, not within 3.3
    along = _far_pieces(make_track, (0.0, 65.0))
    assert stitch_tracks(along, CondenseConfig(), RAYS)[1] == 1
    assert stitch_tracks(along, CondenseConfig(stitch_gate=3.4), RAYS)[1] == 1
    assert stitch_tracks(along, CondenseConfig(stitch_gate=3.3), RAYS)[1] == 0
    assert stitch_tracks(along, CondenseConfig(stitch_gate=0.0), RAYS)[1] == 0  # off
    assert stitch_tracks(along, CondenseConfig(stitch_max_m=14.0), RAYS)[1] == 0  # too far
    # 9 m apart across the line of sight (a camera 9 m east, the sign 50 m ahead of it):
    # d^2 = 9^2 / (0.25 + 0.25) = 162, far outside the gate; 9 m is beyond the radius too
    across = _far_pieces(make_track, (9.0, 50.0), second_camera=(9.0, 0.0))
    assert stitch_tracks(across, CondenseConfig(), RAYS)[1] == 0
    assert stitch_tracks(across, CondenseConfig(stitch_radius_m=10.0), RAYS)[1] == 1
    # the gate asks the label rule too: a YIELD 15 m on is another sign
    other = along.copy()
    other.loc[other["track_id"] == 2, "label"] = "R1-2"
    assert stitch_tracks(other, CondenseConfig(), RAYS)[1] == 0


def test_doubtful_single_sightings_are_dropped(make_track):
    tracks = pd.concat(
        [
            make_track([(0, 0)], (5.0, 40.0), track_id=1, scores=[0.45]),  # doubtful, once
            make_track([(0, 0)], (5.0, 60.0), track_id=2, scores=[0.8], first_detection_id=1),
            make_track([(0, 0), (0, 7)], (5.0, 80.0), track_id=3, scores=[0.3, 0.3],
                       first_detection_id=2),
        ]
    )  # fmt: skip
    # three signs in one frame, boxed apart (not one sign boxed three times)
    shift = 40.0 * (tracks["track_id"].to_numpy() - 1)
    tracks["x1"], tracks["x2"] = np.float32(100 + shift), np.float32(120 + shift)
    cfg = CondenseConfig(sign_filter="count", min_detections=2, single_min_score=0.6)
    assert sorted(condense(tracks, cfg).table["sign_id"]) == [2, 3]
    strict = CondenseConfig(sign_filter="count", min_detections=2, single_min_score=1.0)
    assert len(condense(tracks, strict).table) == 1
    assert len(condense(tracks, CondenseConfig(sign_filter="none")).table) == 3  # the paper
    assert condense(tracks.iloc[:1], cfg).table.empty  # every sign dropped: an empty table


@pytest.mark.parametrize(
    "field, value",
    [
        ("stitch_radius_m", -1.0),
        ("min_detections", 0),
        ("single_min_score", 1.5),
        ("min_confidence", 1.5),
        ("stitch_overlap_iou", 1.5),
        ("stitch_gate", -1.0),
        ("stitch_max_m", float("nan")),
    ],
)
def test_bad_settings_are_named(field, value):
    with pytest.raises(ConfigError, match=field):
        CondenseConfig(**{field: value})
