from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from signhunter.condense.config import CondenseConfig
from signhunter.condense.rays import least_squares_point
from signhunter.condense.stage import condense, fallback_counts
from signhunter.errors import InputError, SchemaError
from signhunter.geo import haversine_m, local_en_inverse, offset_to_position, position_to_offset
from signhunter.tables import SIGNS, TRACKS, empty_frame, to_arrow

METHODS = ["foi", "weighted", "triangulation", "mrf"]


def test_least_squares_point_of_lines_that_do_not_meet():
    # lines x = 0 and x = 2 (north) and y = 0 (east): minimise x^2 + (x - 2)^2 + y^2 -> (1, 0)
    origin = np.array([[0.0, 0.0], [2.0, 5.0], [-3.0, 0.0]])
    direction = np.array([[0.0, 1.0], [0.0, 1.0], [1.0, 0.0]])
    assert least_squares_point(origin, direction) == pytest.approx([(0 + 2) / 2, 0.0])


@pytest.mark.parametrize("method", METHODS)
def test_stage_writes_a_valid_signs_table(make_track, method):
    tracks = pd.concat(
        [
            make_track([(0, 0), (0, 8), (0, 16)], (6.0, 40.0), track_id=7, segment="b"),
            make_track([(0, 0)], (-5.0, 20.0), track_id=3, segment="a", first_detection_id=10),
        ],
        ignore_index=True,
    )
    signs = condense(tracks, CondenseConfig(method=method, sign_filter="none")).table
    to_arrow(signs, SIGNS)  # raises if the schema is off
    assert list(signs.sign_id) == [3, 7]  # ordered by segment, then first frame
    assert list(signs.n_detections) == [1, 3]
    assert list(signs.first_frame) == [0, 0] and list(signs.last_frame) == [0, 2]
    assert set(signs.method) == {method}
    assert signs.score.iloc[1] == pytest.approx(0.9)
    if method in ("triangulation", "mrf"):
        assert fallback_counts(signs) == {"one view": 1}
    else:
        assert fallback_counts(signs) == {}


def test_empty_tracks_give_an_empty_signs_table():
    signs = condense(empty_frame(TRACKS), CondenseConfig(method="mrf")).table
    assert signs.empty
    to_arrow(signs, SIGNS)


def test_track_over_two_segments_is_an_input_error(make_track):
    a = make_track([(0, 0)], (5.0, 20.0), track_id=1, segment="a")
    b = make_track([(0, 8)], (5.0, 20.0), track_id=1, segment="b", first_detection_id=5)
    with pytest.raises(InputError, match="track 1 spans segments 'a', 'b'"):
        condense(pd.concat([a, b], ignore_index=True), source="t.parquet")


def test_missing_column_is_a_schema_error(make_track):
    with pytest.raises(SchemaError, match="forward_m"):
        condense(make_track([(0, 0)], (5.0, 20.0)).drop(columns="forward_m"))


def test_nan_position_is_a_schema_error(make_track):
    df = make_track([(0, 0), (0, 8)], (5.0, 20.0))
    df.loc[0, "lat"] = np.nan
    with pytest.raises(SchemaError, match="'lat'"):
        condense(df)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lat=st.floats(-60, 60),
    lon=st.floats(-179.99, 179.99),
    cams=st.lists(
        st.tuples(st.floats(5, 100), st.floats(0, 360), st.floats(0, 360)), min_size=1, max_size=6
    ),
    method=st.sampled_from(METHODS),
)
def test_detections_at_one_point_condense_to_that_point(lat, lon, cams, method):
    # cameras at distance r, direction a from the sign, looking along heading h
    r, a, h = (np.array(v) for v in zip(*cams, strict=True))
    cam_lat, cam_lon = local_en_inverse(
        lat, lon, r * np.sin(np.radians(a)), r * np.cos(np.radians(a))
    )
    cam_lon = (cam_lon + 180.0) % 360.0 - 180.0
    fwd, left = position_to_offset(cam_lat, cam_lon, h, lat, lon)
    p_lat, p_lon = offset_to_position(cam_lat, cam_lon, h, fwd, left)
    n = len(r)
    df = pd.DataFrame(
        {
            "detection_id": np.arange(n),
            "segment": "s",
            "image": "i.jpg",
            "frame": np.arange(n),
            "camera_lat": cam_lat,
            "camera_lon": cam_lon,
            "camera_heading": h,
            "x1": 0.0,
            "y1": 0.0,
            "x2": 1.0,
            "y2": 1.0,
            "label": "R1-1",
            "score": 0.5,
            "forward_m": fwd,
            "left_m": left,
            "lat": p_lat,
            "lon": p_lon,
            "track_id": 1,
        }
    )
    sign = condense(df, CondenseConfig(method=method, sign_filter="none")).table.iloc[0]
    assert haversine_m(sign.lat, sign.lon, lat, lon) < 0.01
