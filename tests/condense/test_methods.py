from __future__ import annotations

import numpy as np
import pytest

from signhunter.condense.base import Track
from signhunter.condense.config import CondenseConfig
from signhunter.condense.methods import get_condenser
from signhunter.condense.rays import angle_spread_deg
from signhunter.condense.weighted import weighted_mode
from signhunter.errors import ConfigError
from signhunter.geo import haversine_m, local_en, local_en_inverse

LAT0, LON0 = 44.1679, -73.2520
# a car driving north along x = 0, 8 m per frame; a sign 6 m to the right, 40 m up the road
CAMERAS = [(0.0, 8.0 * k) for k in range(4)]
SIGN = (6.0, 40.0)


def as_track(df) -> Track:
    return Track.from_frame(int(df.track_id.iloc[0]), "seg", df)


def sign_latlon(east, north):
    lat, lon = local_en_inverse(LAT0, LON0, east, north)
    return float(lat), float(lon)


def test_unknown_method_names_the_choices():
    with pytest.raises(ConfigError, match="expected one of foi, mrf, triangulation, weighted"):
        get_condenser("kalman")


def test_bearing_follows_the_offset_convention(make_track):
    # heading north; ahead-left 45 degrees is north-west (315), ahead-right is north-east (45)
    df = make_track([(0, 0), (0, 1)], None, offsets=[(10.0, 10.0), (10.0, -10.0)])
    assert as_track(df).bearing_deg == pytest.approx([315.0, 45.0])


def test_foi_returns_the_last_frame_position_and_class(make_track):
    df = make_track(CAMERAS, SIGN, labels=["R1-1", "R1-1", "R2-1", "W1-1"])
    est = get_condenser("foi").estimate(as_track(df), CondenseConfig())
    assert (est.lat, est.lon, est.label) == (df.lat.iloc[-1], df.lon.iloc[-1], "W1-1")


def test_weighted_is_the_analytic_weighted_mean(make_track):
    # offsets chosen by hand: positions differ, ranges differ
    offsets = [(40.0, -6.0), (30.0, -5.0), (20.0, -7.0)]
    scores = [0.5, 0.8, 1.0]
    df = make_track(CAMERAS[:3], None, offsets=offsets, scores=scores)
    d0 = 10.0
    w = np.array(
        [
            s / (1 + np.hypot(f, left) / d0) ** 2
            for s, (f, left) in zip(scores, offsets, strict=True)
        ]
    )
    est = get_condenser("weighted").estimate(as_track(df), CondenseConfig(weight_d0_m=d0))
    assert est.lat == pytest.approx(float(w @ df.lat) / w.sum(), abs=1e-12)
    assert est.lon == pytest.approx(float(w @ df.lon) / w.sum(), abs=1e-12)
    assert est.fallback == ""


def test_weighted_mode_sums_scores():
    labels = np.array(["A", "B", "B", "A", "A"], dtype=object)
    # A: 0.2 + 0.2 + 0.2 = 0.6 < B: 0.4 + 0.4 = 0.8
    assert weighted_mode(labels, np.array([0.2, 0.4, 0.4, 0.2, 0.2])) == "B"
    # a tie on score goes to more votes: A 3 x 0.2 = B 2 x 0.3
    assert weighted_mode(labels, np.array([0.2, 0.3, 0.3, 0.2, 0.2])) == "A"


def test_triangulation_recovers_the_point_within_a_centimetre(make_track):
    # three rays from cameras at known positions through a known point, ranges deliberately
    # wrong (x1.5): triangulation uses only the bearings
    df = make_track(CAMERAS[:3], SIGN, range_scale=1.5)
    est = get_condenser("triangulation").estimate(as_track(df), CondenseConfig())
    assert est.fallback == ""
    assert haversine_m(est.lat, est.lon, *sign_latlon(*SIGN)) < 0.01


def test_triangulation_minimises_perpendicular_distances(make_track):
    # from (0, 0), (10, 0) and (5, 0) towards (5, 5): north-east, north-west and due north
    df = make_track([(0, 0), (10, 0), (5, 0)], (5.0, 5.0))
    assert as_track(df).bearing_deg == pytest.approx([45.0, 315.0, 0.0], abs=0.5)
    est = get_condenser("triangulation").estimate(as_track(df), CondenseConfig())
    east, north = local_en(LAT0, LON0, est.lat, est.lon)
    assert (float(east), float(north)) == pytest.approx((5.0, 5.0), abs=1e-3)


@pytest.mark.parametrize("method", ["triangulation", "mrf"])
def test_one_view_falls_back_to_weighted(make_track, method):
    df = make_track(CAMERAS[:1], SIGN)
    est = get_condenser(method).estimate(as_track(df), CondenseConfig())
    ref = get_condenser("weighted").estimate(as_track(df), CondenseConfig())
    assert est.fallback == "one view"
    assert (est.lat, est.lon) == (ref.lat, ref.lon)


def test_near_parallel_rays_fall_back(make_track):
    # a sign 2 m right, 140 m ahead: seen from 0 and 8 m, the rays differ by ~0.12 degrees
    df = make_track(CAMERAS[:2], (2.0, 140.0))
    assert angle_spread_deg(np.array([[0.0, 1.0], [np.sin(0.01), np.cos(0.01)]])) == (
        pytest.approx(np.degrees(0.01))
    )
    est = get_condenser("triangulation").estimate(as_track(df), CondenseConfig())
    assert est.fallback == "near-parallel"
    est = get_condenser("mrf").estimate(as_track(df), CondenseConfig())
    assert est.fallback == "no intersection"


def test_diverging_rays_fall_back_as_behind_camera(make_track):
    # from (0,0) towards north-west, from (10,0) towards north-east: the lines meet behind
    df = make_track([(0, 0), (10, 0)], None, offsets=[(5.0, 5.0), (5.0, -5.0)])
    est = get_condenser("triangulation").estimate(as_track(df), CondenseConfig())
    assert est.fallback == "behind camera"


def test_far_intersection_falls_back(make_track):
    # 400 m up the road, 60 m to the right: seen from 0 and 100 m, the rays meet at ~1.5 deg
    df = make_track([(0, 0), (0, 100)], (60.0, 400.0))
    est = get_condenser("triangulation").estimate(as_track(df), CondenseConfig(min_angle_deg=0.5))
    assert est.fallback == "too far"


def test_mrf_recovers_a_consistent_point(make_track):
    df = make_track(CAMERAS, SIGN)
    est = get_condenser("mrf").estimate(as_track(df), CondenseConfig())
    assert est.fallback == ""
    assert haversine_m(est.lat, est.lon, *sign_latlon(*SIGN)) < 0.01


def test_mrf_ignores_a_ray_whose_depth_conflicts(make_track):
    # four consistent rays through SIGN, and a fifth (last camera) whose bearing is off by
    # about 15 degrees: its intersections disagree with every depth estimate, so ICM leaves
    # them off and the sign stays where the four agree; triangulation is dragged away
    cams = CAMERAS + [(0.0, 32.0)]
    exact = make_track(cams, SIGN)
    rot = np.radians(15.0)
    offsets = list(zip(exact.forward_m.astype(float), exact.left_m.astype(float), strict=True))
    f, left = offsets[-1]
    offsets[-1] = (f * np.cos(rot) - left * np.sin(rot), f * np.sin(rot) + left * np.cos(rot))
    df = make_track(cams, None, offsets=offsets)
    target = sign_latlon(*SIGN)
    mrf = get_condenser("mrf").estimate(as_track(df), CondenseConfig())
    tri = get_condenser("triangulation").estimate(as_track(df), CondenseConfig())
    assert haversine_m(mrf.lat, mrf.lon, *target) < 0.01
    assert haversine_m(tri.lat, tri.lon, *target) > 0.5


def test_mrf_depth_conflict_falls_back(make_track):
    # two rays that meet at the sign, but both depth estimates are 60 m too long: the pair's
    # depth disagreement (120 m, weighted 0.1) costs more than leaving both rays alone (2 x 0.8)
    exact = make_track(CAMERAS[:2], SIGN)
    offsets = [
        (f * (1 + 60.0 / np.hypot(f, left)), left * (1 + 60.0 / np.hypot(f, left)))
        for f, left in zip(exact.forward_m.astype(float), exact.left_m.astype(float), strict=True)
    ]
    df = make_track(CAMERAS[:2], None, offsets=offsets)
    est = get_condenser("mrf").estimate(as_track(df), CondenseConfig())
    assert est.fallback == "depth conflict"


@pytest.mark.parametrize(
    "kwargs",
    [
        {"weight_d0_m": 0},
        {"max_range_m": float("nan")},
        {"min_angle_deg": 95},
        {"mrf_depth_weight": 0.6, "mrf_multiview_weight": 0.5},
        {"mrf_icm_sweeps": 0},
    ],
)
def test_bad_config_is_a_config_error(kwargs):
    with pytest.raises(ConfigError):
        CondenseConfig(**kwargs)
