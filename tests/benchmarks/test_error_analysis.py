"""The analysis benchmarks' arithmetic on hand-made tables: the GPS floor of a world, a map's
error split into the GPS part and its own, and the resolution of a move."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks.moved_resolution import best_recall, measured_sigma
from benchmarks.position_error import gps_offsets, split_errors, summary, world_floor
from signhunter.geo import local_en_inverse

LAT0, LON0 = 44.1679, -73.2520


def poses(offsets):
    """One segment's frames: true camera at (10 k, 0) m, recorded at that plus ``offsets[k]``."""
    rows = []
    for k, (de, dn) in enumerate(offsets):
        t_lat, t_lon = local_en_inverse(LAT0, LON0, 10.0 * k, 0.0)
        c_lat, c_lon = local_en_inverse(LAT0, LON0, 10.0 * k + de, dn)
        rows.append({"segment": "seg_000", "year": 2012, "frame": k, "true_lat": float(t_lat),
                     "true_lon": float(t_lon), "camera_lat": float(c_lat),
                     "camera_lon": float(c_lon)})  # fmt: skip
    return pd.DataFrame(rows)


def test_gps_offsets_are_recorded_minus_true():
    got = gps_offsets(poses([(3.0, 4.0), (-1.0, 0.0)]))
    assert got["gps_e"].tolist() == pytest.approx([3.0, -1.0], abs=1e-6)
    assert got["gps_n"].tolist() == pytest.approx([4.0, 0.0], abs=1e-6)


def test_the_world_floor_averages_each_signs_frames_first():
    # sign A boxed in frames 0 and 1 (offsets (3, 4) and (3, -4): mean (3, 0), size 3), sign B
    # in frame 2 ((0, 2): size 2): the floor is (3 + 2) / 2 = 2.5 m
    p = poses([(3.0, 4.0), (3.0, -4.0), (0.0, 2.0)])
    ann = pd.DataFrame(
        {"segment": "seg_000", "year": 2012, "frame": [0, 1, 2], "sign_id": ["A", "A", "B"]}
    )
    got = world_floor(ann, p)
    assert got == {"boxed_signs": 2, "mean_gps_offset_m": pytest.approx(2.5, abs=1e-6)}


def test_a_maps_error_splits_into_the_gps_part_and_its_own():
    # the truth at (0, 20); the sign predicted at (3, 24): 5 m off. Its frames 0-1 were
    # recorded 3 m east: the GPS part (3, 0), its own (0, 4): |error| 5, |gps| 3, own 4
    p = poses([(3.0, 0.0), (3.0, 0.0), (9.0, 9.0)])
    t_lat, t_lon = local_en_inverse(LAT0, LON0, 0.0, 20.0)
    p_lat, p_lon = local_en_inverse(LAT0, LON0, 3.0, 24.0)
    signs = pd.DataFrame({"segment": ["seg_000"], "sign_id": [7], "first_frame": [0],
                          "last_frame": [1]})  # fmt: skip
    matches = pd.DataFrame({"segment": ["seg_000"], "outcome": ["TP"], "pred_sign_id": [7],
                            "truth_sign_id": ["A"], "pred_lat": [float(p_lat)],
                            "pred_lon": [float(p_lon)], "truth_lat": [float(t_lat)],
                            "truth_lon": [float(t_lon)]})  # fmt: skip
    got = summary(split_errors(signs, matches, p))
    assert got["mean_error_m"] == pytest.approx(5.0, abs=1e-3)
    assert got["mean_gps_offset_m"] == pytest.approx(3.0, abs=1e-6)
    assert got["mean_own_error_m"] == pytest.approx(4.0, abs=1e-3)


def test_a_move_is_found_when_the_noise_is_small_and_never_when_it_is_large():
    # noise of 5 cm against moves of 1.5-6 m: a cut near 1 m finds every move; at 5 m per
    # axis no cut keeps the precision at 0.8 with 1 move per 15 unchanged signs
    small = best_recall(0.05, 1 / 15, 1.5, 6.0, 20_000, 0)
    assert small["recall"] == pytest.approx(1.0) and small["cut_m"] < 1.5
    assert best_recall(5.0, 1 / 15, 1.5, 6.0, 20_000, 0)["recall"] == 0.0


def test_the_measured_sigma_is_the_robust_spread_of_the_unchanged_pairs():
    # displacements +-1 m east and north on four unchanged pairs: |d - median| = 1 everywhere,
    # sigma 1.4826; the moved pair is left out
    changes = pd.DataFrame({"change": ["unchanged"] * 4 + ["moved"],
                            "east_m": [1.0, -1.0, 1.0, -1.0, 20.0],
                            "north_m": [1.0, -1.0, -1.0, 1.0, 0.0]})  # fmt: skip
    got = measured_sigma(changes)
    assert got == {"unchanged_pairs": 4, "sigma_m": pytest.approx(1.4826)}
    assert measured_sigma(changes.iloc[4:]) == {"unchanged_pairs": 0, "sigma_m": None}
