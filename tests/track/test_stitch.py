from __future__ import annotations

import numpy as np

from signhunter.track.assembly import LayoutMemory
from signhunter.track.stitch import stitch_pieces

LAT0, LON0 = 44.0, -73.0
M_PER_DEG_LAT = 111_132.0  # enough for metres over a few metres of latitude


def pieces(ids, frames, north_m, labels=None, memory=None, radius=8.0, gap=10):
    n = len(ids)
    lat = LAT0 + np.asarray(north_m, float) / M_PER_DEG_LAT
    return stitch_pieces(
        np.asarray(ids, np.int64),
        np.asarray(frames, np.int64),
        lat,
        np.full(n, LON0),
        np.full(n, 20.0),
        np.asarray(labels or ["R1-1"] * n, object),
        np.ones(n),
        memory or LayoutMemory(),
        radius,
        gap,
    )


def test_two_pieces_of_one_sign_are_joined():
    # piece 4 at frames 0-1, piece 9 at frames 5-6, 3 m apart: one sign
    out, joins = pieces([4, 4, 9, 9], [0, 1, 5, 6], [40, 40, 43, 43])
    assert out.tolist() == [4, 4, 4, 4] and joins == 1


def test_pieces_are_kept_apart_by_gap_label_distance_and_shared_frames():
    # 12 frames missed between (frame 1 -> 13): over a gap of 10
    assert pieces([4, 4, 9], [0, 1, 13], [40, 40, 40])[1] == 0
    assert pieces([4, 4, 9], [0, 1, 12], [40, 40, 40])[1] == 1  # 10 missed: joined
    assert pieces([4, 9], [0, 2], [40, 40], labels=["R1-1", "W1-1"])[1] == 0
    assert pieces([4, 9], [0, 2], [40, 49], radius=8.0)[1] == 0  # 9 m > 8 m
    assert pieces([4, 9, 9], [0, 0, 2], [40, 40, 40])[1] == 0  # both in frame 0: two signs


def test_the_closer_piece_wins_and_chains_follow_time():
    # 9 (frames 3-4) is 1 m from 4, 7 (frames 3-4) is 5 m: 4 -> 9 -> 12 (frames 7-8)
    ids = [4, 4, 9, 9, 7, 7, 12, 12]
    frames = [0, 1, 3, 4, 3, 4, 7, 8]
    north = [40, 40, 41, 41, 45, 45, 41, 41]
    out, joins = pieces(ids, frames, north)
    assert out.tolist() == [4, 4, 4, 4, 7, 7, 4, 4] and joins == 2


def test_a_piece_that_stood_the_other_side_of_a_third_is_not_joined():
    # chevrons A (5) left of B (6) in frames 0-1; B goes on; C (8) right of B in frames 5-6.
    # A and C share label and place: only the layout says they are two signs.
    memory = LayoutMemory()
    left, middle, right = (100, 100, 120, 120), (122, 100, 142, 120), (144, 100, 164, 120)
    for _ in range(2):
        memory.record([5, 6], np.array([left, middle], float), [0, 0])
        memory.record([6, 8], np.array([middle, right], float), [0, 0])
    ids = [5, 5, 6, 6, 6, 6, 8, 8]
    frames = [0, 1, 0, 1, 5, 6, 5, 6]
    north = [40.0] * 8
    out, joins = pieces(ids, frames, north, memory=memory)
    assert joins == 0 and out.tolist() == ids
    # without the layout, A and C would be one sign
    assert pieces(ids, frames, north)[1] == 1
