from __future__ import annotations

import math

import numpy as np
import pytest
from track_helpers import det_row, frame_table

from signhunter.errors import ConfigError
from signhunter.track.config import TrackConfig
from signhunter.track.features import det_arrays
from signhunter.track.parallax import azimuth_range, parallax_excess, with_parallax
from signhunter.track.stage import track


def arrays(rows):
    df = frame_table(rows)
    return det_arrays(df, (), 1920, 1080, df["frame"].to_numpy())


def test_azimuth_and_range_run_from_the_camera_to_the_predicted_sign():
    # camera at the origin; signs 40 m north, and 30 m east and 40 m north
    az, r = azimuth_range(arrays([det_row(0, 0, 0.0, 0.0, 40.0), det_row(1, 0, 0.0, 30.0, 40.0)]))
    np.testing.assert_allclose(az, [0.0, math.degrees(math.atan2(30, 40))], atol=1e-6)
    np.testing.assert_allclose(r, [40.0, 50.0], atol=1e-4)


def test_a_standing_car_allows_only_the_turn_its_gps_step_can_make():
    # the car stands (no step); sign a 40 m due north, sign b 40 m away at 30 degrees. With
    # 2 m of slack and half the farther range (20 m), a still sign turns at most asin(2 / 20)
    a = arrays([det_row(0, 0, 0.0, 0.0, 40.0)])
    b = arrays(
        [det_row(1, 1, 0.0, 40 * math.sin(math.radians(30)), 40 * math.cos(math.radians(30)))]
    )
    excess = parallax_excess(a, b, slack_m=2.0, range_factor=0.5, heading_jump_deg=10.0)
    assert excess.shape == (1, 1)
    assert excess[0, 0] == pytest.approx(30 - math.degrees(math.asin(2 / (0.5 * 40))), abs=1e-5)


def test_a_driving_car_allows_the_parallax_of_its_step():
    # 10 m driven north; one sign at (10, 40) from the first camera: its azimuth turns from
    # atan(10 / 40) to atan(10 / 30), well inside asin((10 + 2) / (0.5 * hypot(10, 40)))
    a = arrays([det_row(0, 0, 0.0, 10.0, 40.0)])
    b = arrays([det_row(1, 1, 10.0, 10.0, 40.0)])
    turn = math.degrees(math.atan2(10, 30) - math.atan2(10, 40))
    allowed = math.degrees(math.asin(12 / (0.5 * math.hypot(10, 40))))
    assert parallax_excess(a, b, 2.0, 0.5, 10.0)[0, 0] == pytest.approx(turn - allowed, abs=1e-4)
    # a baseline (12 m with the slack) over half the farther range (hypot(3, 14) / 2) allows
    # any turn: the bound is 90 degrees
    near_a = arrays([det_row(2, 0, 0.0, 3.0, 14.0)])
    near_b = arrays([det_row(3, 1, 10.0, -3.0, 14.0)])
    turn = math.degrees(math.atan2(3, 14) + math.atan2(3, 4))
    assert parallax_excess(near_a, near_b, 2.0, 0.5, 10.0)[0, 0] == pytest.approx(
        turn - 90, abs=1e-4
    )


def test_a_compass_jump_is_allowed_whole_and_a_small_turn_is_trusted():
    # the car stands; the compass reads 0 then 25 degrees, the box stays at the image's centre,
    # so the sign 40 m ahead is reported at azimuth 0, then 25. A change of heading over 10
    # degrees is allowed whole: 25 - (asin(2 / 20) + 25)
    north = arrays([det_row(0, 0, 0.0, 0.0, 40.0)])
    turned = [40 * math.sin(math.radians(25)), 40 * math.cos(math.radians(25))]
    jumped = arrays([det_row(1, 1, 0.0, *turned, heading=25.0)])
    allowed = math.degrees(math.asin(2 / 20))
    assert parallax_excess(north, jumped, 2.0, 0.5, 10.0)[0, 0] == pytest.approx(
        25 - allowed - 25, abs=1e-4
    )
    # a compass that turned 8 degrees is believed: the sign moved 25 degrees, refused
    crept = arrays([det_row(1, 1, 0.0, *turned, heading=8.0)])
    assert parallax_excess(north, crept, 2.0, 0.5, 10.0)[0, 0] == pytest.approx(
        25 - allowed, abs=1e-4
    )
    # and with no trust in any turn (0), the 8 degrees are allowed too
    assert parallax_excess(north, crept, 2.0, 0.5, 0.0)[0, 0] == pytest.approx(
        25 - allowed - 8, abs=1e-4
    )


def test_refused_pairs_cost_infinity_and_the_others_keep_their_cost():
    a = arrays([det_row(0, 0, 0.0, 0.0, 40.0)])
    b = arrays([det_row(1, 1, 0.0, 0.0, 40.0), det_row(2, 1, 0.0, 20.0, 34.641)])
    out = with_parallax(np.array([[0.2, 0.3]]), a, b, 2.0, 0.5, 3.0, 10.0)
    assert out[0, 0] == 0.2 and out[0, 1] == np.inf
    # a tolerance wider than the 24.3 degree excess lets it through
    assert with_parallax(np.array([[0.2, 0.3]]), a, b, 2.0, 0.5, 25.0, 10.0)[0, 1] == 0.3
    assert with_parallax(np.zeros((0, 2)), a.take([]), b, 2.0, 0.5, 3.0, 10.0).shape == (0, 2)


def test_a_far_sign_of_a_standing_car_does_not_jump_to_another_place():
    # the car stands; a sign 60 m ahead in frame 0, in frame 1 one of the same class 14 m to
    # the east (13.6 degrees off): the geometric cost (14.1 m / 25 m = 0.57) is under the
    # cutoff, so without the gate the two become one track
    rows = [det_row(0, 0, 0.0, 0.0, 60.0), det_row(1, 1, 0.0, 14.0, 58.0)]
    df = frame_table(rows)
    joined = track(df, TrackConfig(method="geometric", parallax_gate=False)).table
    assert joined["track_id"].nunique() == 1
    gated = track(df, TrackConfig(method="geometric")).table
    assert gated["track_id"].nunique() == 2


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("parallax_slack_m", -1.0, "parallax_slack_m must be >= 0"),
        ("parallax_range_factor", 0.0, r"parallax_range_factor must be in \(0, 1\]"),
        ("parallax_range_factor", 1.5, r"parallax_range_factor must be in \(0, 1\]"),
        ("parallax_tolerance_deg", float("nan"), "parallax_tolerance_deg must be >= 0"),
        ("parallax_heading_jump_deg", -1.0, "parallax_heading_jump_deg must be >= 0"),
    ],
)
def test_the_gates_constants_are_checked(field, value, message):
    with pytest.raises(ConfigError, match=message):
        TrackConfig(**{field: value})
