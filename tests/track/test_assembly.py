from __future__ import annotations

from dataclasses import replace

import numpy as np
from track_helpers import det_row, frame_table

from signhunter.track.assembly import LayoutMemory, frame_assemblies, relation, repair
from signhunter.track.config import TrackConfig
from signhunter.track.stage import track

TOP, BOTTOM = (100, 100, 120, 120), (100, 122, 120, 142)  # one post: 22 px apart < 2.5 * 20


def test_frame_assemblies_columns_rows_and_loners():
    boxes = np.array(
        [
            TOP,
            BOTTOM,
            (100, 144, 120, 164),  # a third plate below: still the same post
            (400, 100, 420, 120),  # alone: 280 px right of the post, > 2.5 * 20
            (600, 300, 620, 320),  # a row of two chevrons, 22 px apart
            (622, 300, 642, 320),
            (100, 200, 120, 220),  # below the post, but 56 px > 2.5 * 20 under its last plate
        ],
        np.float32,
    )
    assert frame_assemblies(boxes).tolist() == [0, 0, 0, 1, 2, 2, 3]
    assert frame_assemblies(np.zeros((0, 4))).tolist() == []


def test_relation_axis_and_sign():
    assert relation(TOP, BOTTOM) == (0, 1)  # a above b
    assert relation(BOTTOM, TOP) == (0, -1)
    assert relation((600, 300, 620, 320), (622, 300, 642, 320)) == (1, 1)  # a left of b
    assert relation((622, 300, 642, 320), (600, 300, 620, 320)) == (1, -1)


def test_layout_memory_counts_contradicted_frames():
    memory = LayoutMemory()
    boxes = np.array([TOP, BOTTOM], np.float32)
    for _ in range(2):  # track 9 above track 7, two frames
        memory.record([9, 7], boxes, [0, 0])
    memory.record([9, 5], boxes, [0, 1])  # other assemblies: nothing recorded
    assert memory.contradictions([9, 7], boxes) == 0
    assert memory.contradictions([7, 9], boxes) == 2  # 7 above 9 now: both frames say no
    assert memory.contradictions([9, 5], boxes[::-1]) == 0
    assert memory.stances() == {9: {7: (0, 1)}, 7: {9: (0, -1)}}


def test_repair_restores_the_order_only_within_the_cutoff():
    memory = LayoutMemory()
    boxes = np.array([TOP, BOTTOM], np.float32)
    memory.record([10, 11], boxes, [0, 0])  # track 10 was above 11
    rows, cols = np.array([0, 1]), np.array([1, 0])  # the pairing swapped them
    cost = np.array([[0.3, 0.2], [0.2, 0.3]])
    tracks = [10, 11]
    out = repair(rows, cols, cost, 0.7, tracks.__getitem__, boxes, np.array([0, 0]), memory)
    assert out.tolist() == [0, 1]
    # undoing the swap would need a pair over the cutoff: the pairing stands
    cost = np.array([[0.8, 0.2], [0.2, 0.3]])
    out = repair(rows, cols, cost, 0.7, tracks.__getitem__, boxes, np.array([0, 0]), memory)
    assert out.tolist() == [1, 0]
    # two assemblies: nothing to re-deal
    out = repair(rows, cols, cost, 0.7, tracks.__getitem__, boxes, np.array([0, 1]), memory)
    assert out.tolist() == [1, 0]


def two_plate_post():
    """Two R1-1 plates on one post 40 m north, their GPS estimates swapped by noise in frame 0
    (top at 43 m, bottom at 40 m) and right in frame 1 (top 40 m, bottom 43 m)."""
    rows = [
        det_row(0, 0, 0.0, 5.0, 43.0, box=TOP),
        det_row(1, 0, 0.0, 5.0, 40.0, box=BOTTOM),
        det_row(2, 1, 8.0, 5.0, 40.0, box=(90, 90, 115, 115)),
        det_row(3, 1, 8.0, 5.0, 43.0, box=(90, 118, 115, 143)),
    ]
    return frame_table(rows)


def test_stage_keeps_the_plates_in_their_order():
    # geometric costs: top track -> frame 1's bottom plate 0 m, -> its top plate 3/25 = 0.12:
    # the pairing alone swaps them (ids 0 1 1 0); the remembered order puts them back
    config = TrackConfig(method="geometric", stitch_radius_m=0.0)
    swapped = track(two_plate_post(), replace(config, assemblies=False))
    assert list(swapped.table["track_id"]) == [0, 1, 1, 0]
    assert list(track(two_plate_post(), config).table["track_id"]) == [0, 1, 0, 1]
