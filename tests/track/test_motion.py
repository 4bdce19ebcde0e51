from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from track_helpers import det_row, frame_table

from signhunter.errors import ConfigError
from signhunter.track.config import TrackConfig
from signhunter.track.motion import compensated_overlap, frame_shift, with_motion
from signhunter.track.stage import track

# a column of three alike 20 px plates 30 px apart, and a sign of its own to the right
COLUMN = np.array(
    [[100, 100, 120, 120], [100, 130, 120, 150], [100, 160, 120, 180], [300, 140, 330, 170]],
    np.float64,
)


def moved(box, dx, dy):
    return np.asarray(box, np.float64) + np.array([dx, dy, dx, dy], np.float64)


def test_frame_shift_finds_the_translation_every_box_agrees_on():
    assert frame_shift(COLUMN, moved(COLUMN, 5, -20)) == ((5.0, -20.0), 4)
    # a box the detector missed: three carry the translation
    assert frame_shift(COLUMN, moved(COLUMN[[0, 1, 3]], 5, -20)) == ((5.0, -20.0), 3)
    assert frame_shift(COLUMN[:0], COLUMN) == ((0.0, 0.0), 0)


def test_a_translation_by_one_plate_loses_to_the_one_the_other_sign_confirms():
    # the top plate missed and every box 25 px down: moving by 25 lands the lower two plates
    # and the sign (3); moving by one plate plus 25 (55 px) lands the upper two on the lower
    # two (2, the sign lands nowhere)
    after = moved(COLUMN[[1, 2, 3]], 0, 25)
    assert frame_shift(COLUMN, after) == ((0.0, 25.0), 3)
    # the column alone is ambiguous: 25 px lands the lower two plates, 55 px the upper two,
    # both exactly (support 2, overlap 2.0 either way), so the smaller move wins
    assert frame_shift(COLUMN[:3], after[:2]) == ((0.0, 25.0), 2)


def test_among_equal_support_the_closer_landings_win():
    # two 20 px plates, 10 px apart; after, near them two boxes 3 px off one plate's place
    # or the other's, and 100 px down two boxes exactly where both plates moved by 100 go.
    # Moving by 0 or 3 lands both plates, one exactly and one by 17 * 20 / (800 - 340) =
    # 0.739 (overlap 1.739); moving by 100 lands both exactly (overlap 2): it wins, larger
    # as it is
    before = np.array([[0, 0, 20, 20], [0, 30, 20, 50]], np.float64)
    after = np.concatenate([moved(before[:1], 0, 3), before[1:], moved(before, 0, 100)])
    assert frame_shift(before, after) == ((0.0, 100.0), 2)
    # without the far boxes: 0 and 3 px tie on support and overlap; the smaller wins, its
    # shift the mean of its landings' moves (0 and 3)
    assert frame_shift(before, after[:2]) == ((0.0, 1.5), 2)


def test_the_shift_is_the_mean_of_the_landings():
    # every box moved by (5, -20) give or take a pixel: the mean of the landings' moves
    jitter = np.array([[1, 0], [-1, 1], [0, -1], [0, 0]], np.float64)
    after = COLUMN + np.concatenate([jitter + (5, -20), jitter + (5, -20)], axis=1)
    (dx, dy), support = frame_shift(COLUMN, after)
    assert support == 4 and np.isclose(dx, 5.0) and np.isclose(dy, -20.0)


def test_one_current_box_is_landed_on_once():
    # two earlier boxes on top of each other land on one current box: one box carried
    before = np.array([[0, 0, 20, 20], [0, 0, 20, 20]], np.float64)
    assert frame_shift(before, moved(before[:1], 3, 4)) == ((3.0, 4.0), 1)


def test_compensated_overlap_and_its_support_floor():
    after = moved(COLUMN, 0, 40)  # more than a plate: raw boxes land on the wrong plates
    iou = compensated_overlap(COLUMN[:2], COLUMN, after, min_support=3)
    assert iou.shape == (2, 4)
    np.testing.assert_allclose(iou, [[1, 0, 0, 0], [0, 1, 0, 0]])
    # 4 boxes carry it; asking for 5 turns it off
    assert not compensated_overlap(COLUMN[:2], COLUMN, after, min_support=5).any()


def test_with_motion_lowers_each_frames_tails_by_their_own_translation():
    # tail 0 was last seen in frame 7 (the image since moved 40 px down), tail 1 in frame 8
    # (since moved 10 px right); the current boxes are plate 0 and the sign
    frames = {7: COLUMN, 8: moved(COLUMN, 0, 40)}
    now = moved(COLUMN, 10, 40)
    tails = np.array([COLUMN[0], moved(COLUMN[3], 0, 40)])
    cost = np.array([[0.9, 0.9], [0.9, 0.3]])
    out = with_motion(cost, tails, np.array([7, 8]), now[[0, 3]], frames.__getitem__, 0.5, 2)
    # frame 7 -> now: (10, 40), tail 0 lands on plate 0 exactly: 0.9 - 0.5 * 1
    # frame 8 -> now: (10, 0), tail 1 lands on the sign exactly: 0.3 - 0.5 -> 0 (floor)
    np.testing.assert_allclose(out, [[0.4, 0.9], [0.9, 0.0]])
    np.testing.assert_array_equal(
        with_motion(cost, tails, np.array([7, 8]), now[[0, 3]], frames.__getitem__, 0.0, 2),
        cost,
    )


def jolted_post():
    """Two R1-1 plates on one post 40 m north (top at y 100, bottom at y 130, both 20 px) and
    a W1-1 and an R2-1 beside them, the car standing. Frame 0 sees all four; in frame 1 the
    image jolted 27 px up and the top plate was missed, so the bottom plate's box lies 3 px
    under where the top plate's was."""
    a, b, c, d = (
        (100, 100, 120, 120),
        (100, 130, 120, 150),
        (300, 90, 330, 120),
        (500, 80, 530, 110),
    )
    rows = [
        det_row(0, 0, 0.0, 5.0, 40.0, box=a),
        det_row(1, 0, 0.0, 5.0, 40.0, box=b),
        det_row(2, 0, 0.0, 9.0, 41.0, "W1-1", box=c),
        det_row(3, 0, 0.0, 13.0, 42.0, "R2-1", box=d),
        det_row(4, 1, 0.0, 5.0, 40.0, box=tuple(moved([b], 0, -27)[0])),
        det_row(5, 1, 0.0, 9.0, 41.0, "W1-1", box=tuple(moved([c], 0, -27)[0])),
        det_row(6, 1, 0.0, 13.0, 42.0, "R2-1", box=tuple(moved([d], 0, -27)[0])),
    ]
    return frame_table(rows)


def test_stage_follows_the_jolt():
    # IoU tracker: the bottom plate's jolted box overlaps the top plate's last box by
    # 17 * 20 / (400 + 400 - 340) = 0.739 (cost 0.261), and its own last box not at all (cost
    # 1), so the raw pairing gives it the top plate's track (0); the two signs, 27 px off their
    # 30 px boxes (IoU 3 * 30 / (900 + 900 - 90) = 0.053), start tracks of their own. The
    # translation the three agree on, (0, -27), moves each last box onto its box: the bottom
    # plate's track costs 1 - 1 * 1 = 0 against the top plate's 0.261 - 1 * 0
    config = TrackConfig(method="iou", stitch_radius_m=0.0, assemblies=False)
    raw = track(jolted_post(), replace(config, motion_weight=0.0)).table
    assert list(raw["track_id"]) == [0, 1, 2, 3, 0, 4, 5]
    kept = track(jolted_post(), replace(config, motion_weight=1.0, motion_support=3)).table
    assert list(kept["track_id"]) == [0, 1, 2, 3, 1, 2, 3]


@pytest.mark.parametrize("field,value", [("motion_weight", -0.1), ("motion_support", 1)])
def test_config_rejects(field, value):
    with pytest.raises(ConfigError, match=field):
        TrackConfig(**{field: value})


def test_candidates_taken_a_chunk_at_a_time_give_the_same_translation(monkeypatch):
    import signhunter.track.motion as motion

    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 400, (12, 2))
    before = np.concatenate([xy, xy + rng.uniform(10, 30, (12, 1))], axis=1)
    after = moved(before[rng.permutation(12)[:9]], 7, -12)
    whole = frame_shift(before, after)
    assert whole[1] == 9 and np.allclose(whole[0], (7, -12))
    # 12 x 9 = 108 overlaps a candidate: one candidate a chunk, two, five, and all but one
    for step in (1, 2, 5, 107):
        monkeypatch.setattr(motion, "CHUNK", step * 108)
        assert frame_shift(before, after) == whole
    # the column's tie (25 px against 55 px, the larger candidate first) across chunks
    col_after = moved(COLUMN[[1, 2, 3]], 0, 25)[:2]
    for chunk in (1, 3 * 2 * 1):  # a candidate a chunk; exactly one chunk for all six
        monkeypatch.setattr(motion, "CHUNK", chunk)
        assert frame_shift(COLUMN[:3], col_after) == ((0.0, 25.0), 2)
