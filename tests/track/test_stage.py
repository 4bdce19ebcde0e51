from __future__ import annotations

import numpy as np
import pytest
from track_helpers import det_row, frame_table, two_signs

from signhunter.errors import ConfigError, SchemaError
from signhunter.tables import TRACKS, empty_frame
from signhunter.track.config import SimilarityConfig, TrackConfig
from signhunter.track.stage import track
from signhunter.track.trackers import LearnedTracker, get_tracker


def geometric(**kw):
    """The geometric tracker's frame-to-frame pass alone (stitching off unless asked)."""
    return TrackConfig(method="geometric", **({"stitch_radius_m": 0.0} | kw))


def test_geometric_three_frames_two_tracks():
    result = track(two_signs(), geometric())
    out, summary = result.table, result.summary
    assert list(out["track_id"]) == [0, 1, 0, 1, 0, 1]
    assert summary.tracks == 2 and summary.frames == 3 and summary.segments == 1
    assert set(TRACKS.names) <= set(out.columns)


def test_missed_middle_frame_does_not_split():
    df = two_signs()
    df = df[~((df["frame"] == 1) & (df["label"] == "R1-1"))]  # A missed in frame 1
    out = track(df, geometric(max_gap=2)).table
    a = out[out["label"] == "R1-1"]["track_id"]
    assert a.nunique() == 1
    # the paper's consecutive-frame tracker (max_gap 0) splits it
    out0 = track(df, geometric(max_gap=0)).table
    assert out0[out0["label"] == "R1-1"]["track_id"].nunique() == 2


def test_track_waits_only_max_gap_frames():
    df = two_signs(frames=(0, 4))  # 3 missed frames between
    out = track(df, geometric(max_gap=2)).table
    assert out["track_id"].nunique() == 4
    out = track(df, geometric(max_gap=3)).table
    assert out["track_id"].nunique() == 2
    # stitching joins each sign's two pieces: same label, same place, 4 frames apart <= 10
    result = track(df, geometric(max_gap=2, stitch_radius_m=8.0, stitch_gap=10))
    assert result.table["track_id"].nunique() == 2 and result.summary.stitched == 2
    assert list(result.table["track_id"]) == [0, 1, 0, 1]


def test_cost_over_cutoff_splits():
    # the same sign class 30 m away in the next frame: 30 / 25 > 1 -> cost 1 > 0.7
    rows = [det_row(0, 0, 0.0, 5.0, 40.0), det_row(1, 1, 8.0, 5.0, 70.0)]
    out = track(frame_table(rows), geometric()).table
    assert list(out["track_id"]) == [0, 1]
    # 15 m: cost 0.6 <= 0.7 joins; a cutoff of 0.5 splits it
    rows = [det_row(0, 0, 0.0, 5.0, 40.0), det_row(1, 1, 8.0, 5.0, 55.0)]
    assert list(track(frame_table(rows), geometric()).table["track_id"]) == [0, 0]
    assert list(track(frame_table(rows), geometric(cutoff=0.5)).table["track_id"]) == [0, 1]


def test_geometric_side_flip_splits():
    # same class, 3 m apart but on the other side of the camera: +0.5 and 3/25 -> 0.62; a
    # different class too -> 1.0 and the pair is split
    rows = [det_row(0, 0, 0.0, 1.5 + 0.0, 40.0, "R1-1"), det_row(1, 1, 8.0, -1.5, 40.0, "W1-1")]
    out = track(frame_table(rows), geometric()).table
    assert list(out["track_id"]) == [0, 1]


def test_iou_baseline():
    rows = [
        det_row(0, 0, 0.0, 5.0, 40.0, box=(100, 100, 120, 120)),
        det_row(1, 1, 8.0, 5.0, 40.0, box=(102, 100, 122, 120)),  # IoU 18*20/(22*20)=0.818
        det_row(2, 2, 16.0, 5.0, 40.0, box=(200, 100, 220, 120)),
    ]  # no overlap
    out = track(frame_table(rows), TrackConfig(method="iou", stitch_radius_m=0.0)).table
    assert list(out["track_id"]) == [0, 0, 1]
    # the third box is the same sign at the same place: stitching joins the pieces
    out = track(frame_table(rows), TrackConfig(method="iou")).table
    assert list(out["track_id"]) == [0, 0, 0]


def test_empty_detections_give_empty_tracks():
    result = track(empty_frame("detections"), geometric())
    out, summary = result.table, result.summary
    assert len(out) == 0 and summary.tracks == 0
    assert list(out.columns[: len(TRACKS.names)]) == TRACKS.names
    assert out["track_id"].dtype == np.int64


def test_single_frame_segment():
    df = two_signs(frames=(0,))
    result = track(df, geometric())
    out, summary = result.table, result.summary
    assert list(out["track_id"]) == [0, 1] and summary.single_frame_segments == 1


def test_segments_are_tracked_apart():
    a = two_signs()
    b = two_signs().assign(segment="t", detection_id=lambda d: d["detection_id"] + 100)
    import pandas as pd

    result = track(pd.concat([b, a], ignore_index=True), geometric())

    out, summary = result.table, result.summary
    assert summary.segments == 2 and out["track_id"].nunique() == 4
    assert out.groupby("track_id")["segment"].nunique().max() == 1


def test_signs_table_is_a_schema_error_naming_columns():
    df = two_signs()[["segment", "label", "lat", "lon"]]
    with pytest.raises(SchemaError) as err:
        track(df, geometric())
    assert "detection_id" in str(err.value) and "camera_lat" in str(err.value)
    assert "\n" not in str(err.value)


def test_tracks_table_is_refused():
    df = two_signs().assign(track_id=0)
    with pytest.raises(SchemaError, match="tracks"):
        track(df, geometric())


@pytest.mark.parametrize(
    "field, value, says",
    [("stitch_radius_m", -1.0, "stitch_radius_m must be >= 0"), ("stitch_gap", -1, "stitch_gap")],
)
def test_stitch_settings_are_checked(field, value, says):
    with pytest.raises(ConfigError, match=says):
        TrackConfig(**{field: value})


def test_unknown_method():
    with pytest.raises(ConfigError, match="expected one of geometric, iou, learned"):
        get_tracker("kalman", TrackConfig())


def _tiny_net(classes=("R1-1", "W1-1")):
    import torch

    from signhunter.track.similarity import SimilarityNet

    torch.manual_seed(0)
    return SimilarityNet(SimilarityConfig(classes=classes)).eval()


def test_learned_missing_image_is_counted_and_zero_crops_used():
    from signhunter.errors import InputError

    seen = []

    def load(segment, image):
        seen.append(image)
        if image.endswith("000001.jpg"):
            raise InputError("no such file", image)
        return np.full((200, 400, 3), 128, np.uint8)

    config = TrackConfig(cutoff=1.0)  # an untrained net: accept every pair
    result = track(two_signs(), config, load, tracker=LearnedTracker(config, net=_tiny_net()))
    out, summary = result.table, result.summary
    assert len(summary.skipped_images) == 1 and "000001.jpg" in summary.skipped_images[0]
    assert sorted(seen) == sorted(set(seen))  # each image read once
    assert len(out) == 6 and summary.tracks == 2


def test_learned_cost_is_the_network_output_batched():
    import torch

    from signhunter.track.features import crops, det_arrays, pair_features, snapshot
    from signhunter.track.trackers import SegmentContext

    net = _tiny_net()
    df = two_signs()
    img = np.random.default_rng(0).integers(0, 255, (200, 400, 3), dtype=np.uint8)
    key = df["frame"].to_numpy()
    dets = det_arrays(df, net.config.classes, frame_key=key)
    ctx = SegmentContext(dets, {k: np.flatnonzero(key == k) for k in range(3)}, lambda k: img)
    tracker = LearnedTracker(TrackConfig(), net=net)
    cost = tracker.cost(np.array([0, 1]), np.array([2, 3]), ctx)
    # pair (1, 2) alone through the whole network
    m = net.config
    a, b = dets.take([1]), dets.take([2])

    def snap(k):
        return torch.from_numpy(
            snapshot(dets.take(ctx.frame_rows[k]), m.vocabulary, m.grid, m.position_scale_m)[None]
        )

    with torch.no_grad():
        one = net(
            torch.from_numpy(pair_features(a, b, m.position_scale_m)),
            torch.from_numpy(a.cls),
            torch.from_numpy(b.cls),
            torch.from_numpy(crops(img, a.box)),
            torch.from_numpy(crops(img, b.box)),
            snap(0),
            snap(1),
        )
    assert cost.shape == (2, 2) and ((cost >= 0) & (cost <= 1)).all()
    assert cost[1, 0] == pytest.approx(float(one[0]), abs=1e-5)
