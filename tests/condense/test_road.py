"""The road at a sign from the camera path: side and facing on a bend, worked by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from signhunter.condense.config import CondenseConfig
from signhunter.condense.inventory import InventoryParams, road_directions
from signhunter.condense.road import road_at, segment_poses
from signhunter.condense.stage import condense
from signhunter.geo import local_en_inverse

from .conftest import LAT0, LON0


def _poses(points_en, headings):
    lat, lon = local_en_inverse(LAT0, LON0, *np.asarray(points_en, dtype=np.float64).T)
    return pd.DataFrame(
        {
            "frame": np.arange(len(headings)),
            "camera_lat": lat,
            "camera_lon": lon,
            "camera_heading": np.asarray(headings, dtype=np.float64),
        }
    )


def test_the_two_nearest_poses_give_the_heading_and_the_lateral_offset():
    # a northbound road (poses at 0, 10 and 100 m north); a sign 5 m west at 5 m north: the
    # nearest poses are 0 and 10 m north, both sqrt(50) m away (equal weights), heading 0;
    # left = -e cos 0 + n sin 0 = -(-5) = 5 m from each: on the left
    poses = _poses([(0, 0), (0, 10), (0, 100)], [0.0, 0.0, 0.0])
    heading, left = road_at(poses, *local_en_inverse(LAT0, LON0, -5.0, 5.0))
    assert min(heading[0], 360.0 - heading[0]) == pytest.approx(0.0, abs=1e-6)
    assert left[0] == pytest.approx(5.0, abs=1e-3)
    # headings 350 and 10 degrees average to north (a circular mean, not 180)
    poses = _poses([(0, 0), (0, 10)], [350.0, 10.0])
    heading, _ = road_at(poses, *local_en_inverse(LAT0, LON0, -5.0, 5.0))
    assert min(heading[0], 360.0 - heading[0]) == pytest.approx(0.0, abs=1e-6)


def test_one_pose_is_enough_and_none_is_an_error():
    # one eastbound pose (heading 90): a sign 4 m north of it is 4 m left (-e cos 90 + n sin 90)
    poses = _poses([(0, 0)], [90.0])
    heading, left = road_at(poses, *local_en_inverse(LAT0, LON0, 30.0, 4.0))
    assert heading[0] == pytest.approx(90.0) and left[0] == pytest.approx(4.0, abs=1e-3)
    with pytest.raises(ValueError, match="no camera poses"):
        road_at(poses.iloc[:0], [LAT0], [LON0])


def _bend(make_track):
    """A road north from (0, 0) to (0, 60) that turns west there. Sign 1 stands at (-15, 66),
    north of the westbound leg (on its right), seen from (0, 0) and (0, 50) while driving
    north: 15 m left of those headings. Sign 2, far down the westbound leg, is seen from
    (-10, 60) and (-20, 60) heading west, which puts their poses in the segment."""
    one = make_track([(0, 0), (0, 50)], (-15.0, 66.0), track_id=1)
    two = make_track([(-10, 60), (-20, 60)], (-80.0, 58.0), track_id=2, heading=270.0,
                     first_detection_id=10)  # fmt: skip
    two["frame"] = np.int32([2, 3])
    two["x1"], two["x2"] = np.float32(300), np.float32(320)
    return pd.concat([one, two], ignore_index=True)


def test_on_a_bend_the_side_and_facing_come_from_the_road_at_the_sign(make_track):
    tracks = _bend(make_track)
    assert sorted(segment_poses(tracks)["seg"]["frame"]) == [0, 1, 2, 3]
    cfg = CondenseConfig(sign_filter="none", stitch_radius_m=0.0)
    own = InventoryParams(side_model="offsets", facing_model="heading")
    path = InventoryParams(side_model="path", facing_model="path")
    before = condense(tracks, cfg, inventory=own).table.set_index("sign_id").loc[1]
    after = condense(tracks, cfg, inventory=path).table.set_index("sign_id").loc[1]
    # the detections: 15 m left of a northbound heading; facing 0 + 180
    assert (before["side"], before["facing_deg"]) == ("left", pytest.approx(180.0, abs=1e-3))
    # the road at the sign: the poses (-10, 60) and (-20, 60), both sqrt(25 + 36) m away,
    # heading 270; left = -e cos 270 + n sin 270 = -6 m: on the right; it faces 270 - 180 = 90
    assert after["side"] == "right"
    assert after["facing_deg"] == pytest.approx(90.0, abs=1e-3)


def test_an_unknown_model_is_named():
    with pytest.raises(ValueError, match="side_model must be one of"):
        InventoryParams(side_model="lanes")
    with pytest.raises(ValueError, match="facing_model must be one of"):
        InventoryParams(facing_model="sun")


def test_a_sign_of_a_segment_without_poses_has_no_road(make_track):
    tracks = _bend(make_track)
    signs = pd.DataFrame(
        {"sign_id": [1, 2], "segment": ["seg", "elsewhere"], "lat": [LAT0] * 2, "lon": [LON0] * 2}
    )
    heading, left = road_directions(tracks, signs)
    assert np.isfinite(heading[0]) and np.isfinite(left[0])
    assert np.isnan(heading[1]) and np.isnan(left[1])


def test_poses_of_the_other_pass_and_broken_poses_are_not_read(make_track):
    # a road driven north (poses at (0, 0) and (0, 20) see a sign 5 m east, at 40 m north: on
    # the right) and then south: the southbound poses (-3, 42) and (-3, 38) are the nearest
    # (sqrt(64 + 4) m), but turned 180 degrees from the frames that saw the sign. Read from
    # them the sign would be 8 m left (l = -e cos 180 = e) and face north; from the
    # northbound poses it is 5 m right (l = -e = -5) and faces 180
    north = make_track([(0, 0), (0, 20)], (5.0, 40.0), track_id=1)
    south = make_track([(-3, 42), (-3, 38)], (-8.0, 10.0), track_id=2, heading=180.0,
                       first_detection_id=10)  # fmt: skip
    south["frame"] = np.int32([2, 3])
    south["x1"], south["x2"] = np.float32(300), np.float32(320)
    broken = make_track([(0, 30)], (40.0, 90.0), track_id=3, first_detection_id=20)
    broken["frame"] = np.int32([4])
    broken["camera_heading"] = np.float32(np.nan)  # a pose without a heading is not read
    tracks = pd.concat([north, south, broken], ignore_index=True)
    assert sorted(segment_poses(tracks)["seg"]["frame"]) == [0, 1, 2, 3]
    cfg = CondenseConfig(sign_filter="none", stitch_radius_m=0.0)
    path = InventoryParams(side_model="path", facing_model="path")
    sign = condense(tracks, cfg, inventory=path).table.set_index("sign_id").loc[1]
    assert sign["side"] == "right"
    assert sign["facing_deg"] == pytest.approx(180.0, abs=1e-3)
    # without the sign's own heading every pose is read: the southbound ones
    heading, left = road_at(segment_poses(tracks)["seg"], *local_en_inverse(LAT0, LON0, 5, 40))
    assert heading[0] == pytest.approx(180.0) and left[0] == pytest.approx(8.0, abs=1e-3)
