"""The inventory fields of a condensed sign, with expected values worked by hand."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from signhunter.condense.config import CondenseConfig
from signhunter.condense.inventory import (
    INVENTORY_COLUMNS,
    InventoryParams,
    add_inventory,
    label_vote,
    load_inventory,
    share_post_positions,
    sign_fields,
)
from signhunter.condense.posts import PairVerdict, akin, group_posts, on_one_post, size_drift
from signhunter.condense.stage import condense
from signhunter.errors import ModelError
from signhunter.geo import local_en_inverse

from .conftest import LAT0, LON0

PARAMS = InventoryParams(
    label_near_px=0.0,
    range_rel_sigma=0.15,
    bearing_sigma_rad=0.0,
    gps_sigma_m=0.0,
    ellipse_scale=1.5,
)


def test_label_vote_sums_the_weights_per_label():
    # A: 0.9 + 0.8 = 1.7 against B: 0.95, of 2.65 in all
    label, share, runner, runner_share = label_vote(["A", "A", "B"], [0.9, 0.8, 0.95])
    assert (label, runner) == ("A", "B")
    assert share == pytest.approx(1.7 / 2.65)
    assert runner_share == pytest.approx(0.95 / 2.65)


def test_label_vote_of_one_label_has_no_runner_up():
    assert label_vote(["A", "A"], [0.2, 0.3]) == ("A", 1.0, None, 0.0)


def test_nearness_weights_the_vote_by_box_height(make_track):
    # two far crops of A (10 px tall) against one near crop of B (90 px), h0 = 30 px:
    # A: 2 x 0.9 x 10 / 40 = 0.45, B: 0.9 x 90 / 120 = 0.675 -> B, share 0.675 / 1.125
    track = make_track([(0, -60), (0, -50), (0, -10)], (0, 0), labels=["A", "A", "B"])
    track["y2"] = np.float32([110, 110, 190])
    got = sign_fields(
        track, "seg", LAT0, LON0, InventoryParams(label_near_px=30.0), CondenseConfig()
    )
    assert got["label"] == "B"
    assert got["label_score"] == pytest.approx(0.675 / 1.125, rel=1e-5)
    # without nearness the two A crops win: 1.8 against 0.9
    flat = sign_fields(track, "seg", LAT0, LON0, PARAMS, CondenseConfig())
    assert flat["label"] == "A" and flat["label_score"] == pytest.approx(2 / 3)


def test_the_crop_classifier_scores_vote_when_present(make_track):
    # class_score x det_score x sign_score: A 0.9 + 0.8 = 1.7 against B 0.95
    track = make_track([(0, -30), (0, -20), (0, -10)], (0, 0), labels=["A", "A", "B"])
    track["class_score"] = np.float32([0.9, 0.8, 0.95])
    track["det_score"] = np.float32(1.0)
    track["sign_score"] = np.float32(1.0)
    got = sign_fields(track, "seg", LAT0, LON0, PARAMS, CondenseConfig())
    assert (got["label"], got["label_runner_up"]) == ("A", "B")
    assert got["label_score"] == pytest.approx(1.7 / 2.65, rel=1e-6)


@pytest.mark.parametrize(("left", "side"), [(3.0, "left"), (-3.0, "right")])
def test_side_is_the_sign_of_the_mean_lateral_offset(make_track, left, side):
    # offsets (20, +3): 3 m left of the heading in every frame
    track = make_track([(0, 0), (0, 5)], None, offsets=[(20.0, left), (15.0, left)])
    assert sign_fields(track, "seg", LAT0, LON0, PARAMS, CondenseConfig())["side"] == side


@pytest.mark.parametrize("model", ["heading", "bearing"])
def test_a_sign_north_of_a_northbound_path_faces_south(make_track, model):
    # cameras at 0, 10, 20 m north driving north (heading 0) see a sign at 40 m north: the
    # cameras are due south of it, so its face points to 180 degrees (0 + 180, or the bearing)
    track = make_track([(0, 0), (0, 10), (0, 20)], (0, 40))
    params = InventoryParams(facing_model=model)
    got = sign_fields(track, "seg", *local_en_inverse(LAT0, LON0, 0, 40), params, CondenseConfig())
    assert got["facing_deg"] == pytest.approx(180.0, abs=1e-6)


def test_covariance_from_the_spread_and_the_range_model(make_track):
    # two detections 20 m ahead (rays due north), their positions 2 m east and 2 m west of the
    # sign: spread S = diag(0.5 x 4 + 0.5 x 4, 0) = diag(4, 0); the range model along the ray
    # (north) (0.15 x 20)^2 = 9; bearing and GPS sigmas 0; times k = 1.5:
    # cov_ee = 1.5 x 4 = 6, cov_nn = 1.5 x 9 = 13.5, cov_en = 0
    track = make_track([(0, -20), (0, -20)], None, offsets=[(20.0, 0.0), (20.0, 0.0)])
    lat, lon = local_en_inverse(LAT0, LON0, np.array([2.0, -2.0]), np.zeros(2))
    track["lat"], track["lon"] = lat, lon
    got = sign_fields(track, "seg", LAT0, LON0, PARAMS, CondenseConfig())
    assert got["cov_ee_m2"] == pytest.approx(6.0, rel=1e-5)
    assert got["cov_nn_m2"] == pytest.approx(13.5, rel=1e-5)
    assert got["cov_en_m2"] == pytest.approx(0.0, abs=1e-5)


def test_first_and_last_seen_from_a_time_column(make_track):
    track = make_track([(0, 0), (0, 5), (0, 10)], (3, 30))
    assert np.isnan(sign_fields(track, "s", LAT0, LON0, PARAMS, CondenseConfig())["first_seen"])
    track["time"] = [100.5, 101.5, 102.5]
    got = sign_fields(track, "s", LAT0, LON0, PARAMS, CondenseConfig())
    assert (got["first_seen"], got["last_seen"]) == (100.5, 102.5)


def _signs(tracks: pd.DataFrame, positions: dict[int, tuple[float, float]]) -> pd.DataFrame:
    rows = []
    for tid, (e, n) in positions.items():
        lat, lon = local_en_inverse(LAT0, LON0, e, n)
        mine = tracks[tracks["track_id"] == tid] if len(tracks) else tracks
        label = str(mine["label"].iloc[0]) if len(mine) else "R1-1"
        rows.append(
            {"sign_id": tid, "segment": "seg", "label": label, "lat": float(lat), "lon": float(lon)}
        )
    return pd.DataFrame(rows)


def test_stacked_signs_share_a_post_the_top_one_in_slot_0(make_track):
    # sign 1 over sign 2 in the same three frames, boxes in one column (x 100-120), 1 m apart:
    # one post, 2 in slot 1 (lower: y 130-150), 1 in slot 0; sign 3 beside them (x 200-220,
    # no horizontal overlap) and sign 4 stacked but 10 m away are posts of their own
    cams = [(0, -30), (0, -20), (0, -10)]
    t = [make_track(cams, (3, 0), track_id=k, first_detection_id=10 * k) for k in (1, 2, 3, 4)]
    t[1][["y1", "y2"]] = np.float32([130, 150])  # below sign 1
    t[2][["x1", "x2"]] = np.float32([200, 220])  # beside it
    t[3][["y1", "y2"]] = np.float32([130, 150])
    tracks = pd.concat(t, ignore_index=True)
    signs = _signs(tracks, {1: (3, 0), 2: (3.6, 0.8), 3: (3, 1), 4: (3, 10)})
    post, slot = group_posts(tracks, signs, InventoryParams(post_radius_m=1.5))
    assert post.tolist() == [0, 0, 1, 2]
    assert slot.tolist() == [0, 1, 0, 0]


def test_plates_side_by_side_share_a_post_the_left_one_first(make_track):
    # sign 1 (x 100-120) and sign 2 (x 124-144) in one row (same y 100-120, centres 24 px < 2.5
    # widths apart): one post, the left one in slot 0; sign 3 in the row but 80 px off (> 50
    # px) is a post of its own
    cams = [(0, -30), (0, -20), (0, -10)]
    t = [make_track(cams, (3, 0), track_id=k, first_detection_id=10 * k) for k in (1, 2, 3)]
    t[1][["x1", "x2"]] = np.float32([124, 144])
    t[2][["x1", "x2"]] = np.float32([180, 200])
    tracks = pd.concat(t, ignore_index=True)
    signs = _signs(tracks, {2: (3.3, 0), 1: (3, 0), 3: (3, 0.5)})  # table order: 2 first
    post, slot = group_posts(tracks, signs, InventoryParams(post_radius_m=1.5))
    assert post.tolist() == [0, 0, 1]
    assert slot.tolist() == [1, 0, 0]  # sign 2 (right) after sign 1 (left)


def test_two_posts_are_not_chained_into_one_by_a_single_pair(make_track):
    # four 20 px plates in one row, centres 40 px apart (x 100, 140, 180, 220): neighbours are
    # side by side (40 < 2.5 * 20 = 50 px), signs two or three apart are not (80, 120 px) and
    # were seen so in the same frames. Positions (north) 0, 0.4, 1.2, 1.6 m: the pairs 1-2 and
    # 3-4 (0.4 m) join first, then 2-3 (0.8 m) would join the two posts. Of the posts' four
    # member pairs one (2-3) is together and three (1-3, 1-4, 2-4) apart: 3 > 0.5 * 4 refuses
    # the join, 3 <= 0.75 * 4 lets it through, and single linkage (1: any) chains all four.
    cams = [(0, -30), (0, -20), (0, -10)]
    t = [make_track(cams, (3, 0), track_id=k, first_detection_id=10 * k) for k in (1, 2, 3, 4)]
    for k, x in enumerate((100, 140, 180, 220)):
        t[k][["x1", "x2"]] = np.float32([x, x + 20])
    tracks = pd.concat(t, ignore_index=True)
    signs = _signs(tracks, {1: (3, 0), 2: (3, 0.4), 3: (3, 1.2), 4: (3, 1.6)})

    def posts(share: float) -> list[int]:
        params = InventoryParams(post_radius_m=2.0, post_max_against=share)
        return group_posts(tracks, signs, params)[0].tolist()

    assert posts(0.5) == [0, 0, 1, 1]
    assert posts(0.75) == [0, 0, 0, 0]
    assert posts(1.0) == [0, 0, 0, 0]


def test_a_pair_never_seen_together_neither_joins_nor_parts_a_post(make_track):
    # sign 1 over sign 2 in frames 0-2, sign 3 under sign 2 in frames 3-5 (sign 1 gone): 1-2 and
    # 2-3 are together, 1-3 share no frame and count neither way, so even at a share of 0 (a
    # single pair seen apart refuses a join) the three are one post
    cams = [(0, -30), (0, -20), (0, -10)]
    top, low = make_track(cams, (3, 0), track_id=1), make_track(cams, (3, 0), track_id=3)
    low["frame"] += 3
    mid = make_track(cams * 2, (3, 0), track_id=2, first_detection_id=20)
    mid[["y1", "y2"]] = np.float32([130, 150])
    low[["y1", "y2"]] = np.float32([160, 180])
    low["detection_id"] += 10
    tracks = pd.concat([top, mid, low], ignore_index=True)
    signs = _signs(tracks, {1: (3, 0), 2: (3, 0.3), 3: (3, 0.6)})
    params = InventoryParams(post_radius_m=1.5, post_max_against=0.0)
    assert group_posts(tracks, signs, params)[0].tolist() == [0, 0, 0]


def test_a_post_behind_another_is_told_apart_by_its_range(make_track):
    # sign 2 stacked under sign 1 in every frame, but its range is twice sign 1's in each: two
    # posts one behind the other (median |f1 - f2| / min = 1.0 > 0.5); with the check off
    # (post_range_gap 0) the boxes alone make them one post
    cams = [(0, -30), (0, -20), (0, -10)]
    t = [make_track(cams, (3, 0), track_id=k, first_detection_id=10 * k) for k in (1, 2)]
    t[1][["y1", "y2"]] = np.float32([130, 150])
    t[1]["forward_m"] = t[0]["forward_m"] * 2
    tracks = pd.concat(t, ignore_index=True)
    signs = _signs(tracks, {1: (3, 0), 2: (3, 0.5)})
    apart = InventoryParams(post_radius_m=1.5, post_range_gap=0.5)
    assert group_posts(tracks, signs, apart)[0].tolist() == [0, 1]
    assert group_posts(tracks, signs, InventoryParams(post_radius_m=1.5))[0].tolist() == [0, 0]
    t[1]["forward_m"] = t[0]["forward_m"] * 1.4  # 0.4 <= 0.5: one post
    tracks = pd.concat(t, ignore_index=True)
    assert group_posts(tracks, signs, apart)[0].tolist() == [0, 0]


def _squares(sides, x=500.0, top=100.0) -> pd.DataFrame:
    """Square boxes of these sides, one a frame from 0, centred on ``x``, tops at ``top``."""
    sides = np.asarray(sides, np.float64)
    return pd.DataFrame(
        {"x1": x - sides / 2, "y1": top, "x2": x + sides / 2, "y2": top + sides},
        index=pd.RangeIndex(len(sides), name="frame"),
    )


def test_size_drift_is_the_change_of_the_scale_ratio_near_against_far():
    # box side = 800 px m / range. Sign a at 40 then 20 m (20, 40 px), sign b 10 m behind it at
    # 50 then 30 m (16, 26.67 px): the ratio a / b is 50 / 40 = 1.25 from afar and 30 / 20 =
    # 1.5 near, a drift of log(1.5 / 1.25) = log 1.2. A plate half a sign's size on its post
    # keeps the ratio 2 at every range: no drift. One frame: nothing to compare.
    a, b = _squares([800 / 40, 800 / 20]), _squares([800 / 50, 800 / 30], top=200)
    assert size_drift(a, b) == pytest.approx(np.log(1.2))
    assert size_drift(b, a) == pytest.approx(np.log(1.2))
    plate = _squares([10, 20], top=200)
    assert size_drift(a, plate) == pytest.approx(0.0, abs=1e-12)
    assert size_drift(a.iloc[:1], b.iloc[:1]) == 0.0


def test_a_post_behind_another_is_told_apart_by_the_drift_of_its_size(make_track):
    # sign 2 stacked under sign 1 in four frames, 10 m behind it: sign 1 at 40, 35, 25, 20 m,
    # sign 2 at 50, 45, 35, 30 m (sides 800 / range). Nearest first by the smaller box (sign
    # 2's): frames 3 and 2 (ratios 30 / 20 = 1.5, 35 / 25 = 1.4), then 1 and 0 (45 / 35, 50 /
    # 40 = 1.25). The drift is the difference of the halves' medians (means of two):
    # (log 1.5 + log 1.4 - log(45 / 35) - log 1.25) / 2 = 0.1337: apart at 0.1, one post at
    # 0.15 and with the check off (0).
    cams = [(0, -30), (0, -20), (0, -10), (0, -5)]
    t = [make_track(cams, (3, 0), track_id=k, first_detection_id=10 * k) for k in (1, 2)]
    near, far = np.array([40.0, 35, 25, 20]), np.array([50.0, 45, 35, 30])
    for track, ranges, top in ((t[0], near, 100.0), (t[1], far, 160.0)):
        track[["x1", "y1", "x2", "y2"]] = _squares(800 / ranges, top=top).to_numpy(np.float32)
    tracks = pd.concat(t, ignore_index=True)
    signs = _signs(tracks, {1: (3, 0), 2: (3, 0.5)})
    drift = (np.log(1.5) + np.log(1.4) - np.log(45 / 35) - np.log(1.25)) / 2
    assert drift == pytest.approx(0.1337, abs=1e-4)
    apart = InventoryParams(post_radius_m=1.5, post_max_drift=0.1)
    assert group_posts(tracks, signs, apart)[0].tolist() == [0, 1]
    for off_or_wide in (0.0, 0.15):
        params = InventoryParams(post_radius_m=1.5, post_max_drift=off_or_wide)
        assert group_posts(tracks, signs, params)[0].tolist() == [0, 0]


def test_a_pair_is_together_apart_or_neither():
    # a over a plate half its size: together, a first in both frames. a beside a box 400 px to
    # its right: apart. a over b, whose scale ratio drifts by log 1.2 = 0.18 (the test above):
    # together with no size check, and neither together nor apart at 0.1, a doubt the size
    # check raises without having seen them apart. No shared frame: neither.
    a, b = _squares([800 / 40, 800 / 20]), _squares([800 / 50, 800 / 30], top=200)
    plate = _squares([10, 20], top=200)
    assert on_one_post(a, plate, 0.7) == PairVerdict(together=True, apart=False, a_first=2)
    assert on_one_post(plate, a, 0.7) == PairVerdict(True, False, -2)
    assert on_one_post(a, _squares([20, 40], x=900.0), 0.7) == PairVerdict(False, True, 0)
    assert on_one_post(a, b, 0.7) == PairVerdict(True, False, 2)
    assert on_one_post(a, b, 0.7, max_drift=0.1) == PairVerdict(False, False, 0)
    later = _squares([10, 20], top=200).set_axis(pd.Index([5, 6], name="frame"))
    assert on_one_post(a, later, 0.7) == PairVerdict(False, False, 0)


def test_labels_are_akin_by_code_partners_or_family():
    assert akin("R1-1", "R1-1")
    assert akin("R1-1", "D3-1") and akin("D3-1", "R1-1")  # catalogue partners (either way)
    assert akin("D10-2", "D10-3")  # one family (guide)
    assert not akin("M1-4", "W1-8")  # a route marker and a warning sign
    assert akin("gtsdb-12", "W1-8")  # a code the catalogue does not know: no doubt raised


def test_a_pair_stacked_in_few_of_its_shared_frames_is_apart_at_a_higher_share():
    # g over h in frames 0 and 1, h 400 px to the right in frame 2: stacked in 2 of 3 shared
    # frames, together at the usual half (2 >= 0.5 * 3) and at 2/3, apart at 0.75 or all
    g = _squares([20, 22, 24])
    h = _squares([10, 11, 12], top=200)
    h.loc[2, ["x1", "x2"]] = h.loc[2, ["x1", "x2"]] + 400.0
    for share in (0.5, 2 / 3):
        assert on_one_post(g, h, 0.7, min_together=share).together
    for share in (0.75, 1.0):
        assert on_one_post(g, h, 0.7, min_together=share) == PairVerdict(False, True, 0)


def _stacked_pair(make_track, labels, north_m, beside_in_last=False):
    """Sign 1 over sign 2 in three frames (or beside it in the last), 3 m apart north."""
    cams = [(0, -30), (0, -20), (0, -10)]
    t = [
        make_track(cams, (3, 0), track_id=k, first_detection_id=10 * k, labels=[lab] * 3)
        for k, lab in zip((1, 2), labels, strict=True)
    ]
    t[1][["y1", "y2"]] = np.float32([130, 150])
    if beside_in_last:
        t[1].loc[2, ["x1", "x2"]] = np.float32([400, 420])
    tracks = pd.concat(t, ignore_index=True)
    return tracks, _signs(tracks, {1: (3, 0), 2: (3, north_m)})


def test_signs_of_labels_not_akin_join_only_nearer_and_stacked_more(make_track):
    # a route marker over a warning sign 3 m apart: one post at a 12 m radius; a radius of 2 m
    # for labels not akin parts them, 4 m does not; a route marker over its partner M3-2 (akin)
    # keeps its post at 2 m
    unakin, kin = ("M1-4", "W1-8"), ("M1-4", "M3-2")

    def posts(labels, beside=False, **kw):
        tracks, signs = _stacked_pair(make_track, labels, 3.0, beside)
        return group_posts(tracks, signs, InventoryParams(post_radius_m=12.0, **kw))[0].tolist()

    assert posts(unakin) == [0, 0]
    assert posts(unakin, post_radius_unakin_m=2.0) == [0, 1]
    assert posts(unakin, post_radius_unakin_m=4.0) == [0, 0]
    assert posts(kin, post_radius_unakin_m=2.0) == [0, 0]
    # beside each other in the last frame: stacked in 2 of 3, enough for any pair at the usual
    # half, not for labels not akin that must be stacked in every shared frame
    assert posts(unakin, beside=True) == [0, 0]
    assert posts(unakin, beside=True, post_min_together_unakin=1.0) == [0, 1]
    assert posts(kin, beside=True, post_min_together_unakin=1.0) == [0, 0]


def test_a_pair_detected_together_in_few_of_its_frames_is_not_linked():
    # c in frames 0-4, d in frames 3-7, over it in the two they share (3 and 4): 2 shared of
    # the 5 frames of the less-seen one (either: 5 each), a share of 0.4. At a least share of
    # 0.5 the pair is neither together nor apart (its boxes do stack); at 0.4 or off, together.
    # A plate e seen only in frames 3 and 4, under c: 2 of its 2 frames, together at any share.
    c = _squares([20, 22, 24, 26, 28])
    d = _squares([10, 11, 12, 13, 14], top=200).set_axis(pd.RangeIndex(3, 8, name="frame"))
    e = _squares([13, 14], top=200).set_axis(pd.RangeIndex(3, 5, name="frame"))
    assert on_one_post(c, d, 0.7, min_shared=0.5) == PairVerdict(False, False, 0)
    for share in (0.0, 0.4):
        assert on_one_post(c, d, 0.7, min_shared=share) == PairVerdict(True, False, 2)
    assert on_one_post(c, e, 0.7, min_shared=1.0) == PairVerdict(True, False, 2)


def test_posts_refuse_a_pair_seen_together_in_too_few_frames(make_track):
    # sign 2 under sign 1, but detected in frames 2-5 against sign 1's 0-3: 2 shared of 4, a
    # share of 0.5. A least share of 0.6 keeps them apart; 0.5 or off makes one post.
    cams = [(0, -30), (0, -25), (0, -20), (0, -15)]
    t = [make_track(cams, (3, 0), track_id=k, first_detection_id=10 * k) for k in (1, 2)]
    t[1][["y1", "y2"]] = np.float32([130, 150])
    t[1]["frame"] += 2
    tracks = pd.concat(t, ignore_index=True)
    signs = _signs(tracks, {1: (3, 0), 2: (3, 0.5)})
    apart = InventoryParams(post_radius_m=1.5, post_min_shared=0.6)
    assert group_posts(tracks, signs, apart)[0].tolist() == [0, 1]
    for share in (0.0, 0.5):
        params = InventoryParams(post_radius_m=1.5, post_min_shared=share)
        assert group_posts(tracks, signs, params)[0].tolist() == [0, 0]


def test_a_pair_the_range_check_refuses_does_not_part_its_post(make_track):
    # signs 1, 2, 3 stacked in every frame, ranges 1, 1.5 and 2 times sign 1's: at a range gap
    # of 0.5, 1-2 (0.5) and 2-3 (0.5 / 1.5) are linked and 1-3 (1.0) refused. Refused by the
    # range alone, 1-3 counts neither way, so even at a share of 0 the three are one post; a
    # pair seen apart would have kept sign 3 out.
    cams = [(0, -30), (0, -20), (0, -10)]
    t = [make_track(cams, (3, 0), track_id=k, first_detection_id=10 * k) for k in (1, 2, 3)]
    for k, (top, times) in enumerate(((100, 1.0), (130, 1.5), (160, 2.0))):
        t[k][["y1", "y2"]] = np.float32([top, top + 20])
        t[k]["forward_m"] = t[0]["forward_m"] * times
    tracks = pd.concat(t, ignore_index=True)
    signs = _signs(tracks, {1: (3, 0), 2: (3, 0.3), 3: (3, 0.6)})
    params = InventoryParams(post_radius_m=1.5, post_range_gap=0.5, post_max_against=0.0)
    post, slot = group_posts(tracks, signs, params)
    assert post.tolist() == [0, 0, 0]
    assert slot.tolist() == [0, 1, 2]


def test_the_signs_of_one_post_share_its_position():
    # two members of post 0, 2 m apart east, their own covariances (less the GPS share k g^2 =
    # 0.5 * 2^2 = 2 on both axes) 1 and 3 m^2 east, 2 m^2 north: the information-weighted east
    # is (0 / 1 + 2 / 3) / (1 / 1 + 1 / 3) = 0.5 m, the north 0 (both at 0); each keeps its own
    # covariance grown by k d^2 east: 3 + 0.5 * 0.25 = 3.125 and 5 + 0.5 * 2.25 = 6.125. A
    # sign alone on post 1 is left where it is.
    params = InventoryParams(gps_sigma_m=2.0, ellipse_scale=0.5)
    signs = _signs(pd.DataFrame(), {1: (0, 0), 2: (2, 0), 3: (9, 9)})
    signs["post_id"] = [0, 0, 1]
    signs["cov_ee_m2"] = [3.0, 5.0, 4.0]
    signs["cov_en_m2"] = 0.0
    signs["cov_nn_m2"] = [4.0, 4.0, 4.0]
    alone = signs.loc[2, ["lat", "lon"]].tolist()
    share_post_positions(signs, params)
    lat, lon = local_en_inverse(LAT0, LON0, 0.5, 0.0)
    for k in (0, 1):
        assert signs.loc[k, "lat"] == pytest.approx(float(lat), abs=1e-9)
        assert signs.loc[k, "lon"] == pytest.approx(float(lon), abs=1e-9)
    assert signs["cov_ee_m2"].tolist() == pytest.approx([3.125, 6.125, 4.0], abs=1e-5)
    assert signs["cov_nn_m2"].tolist() == pytest.approx([4.0, 4.0, 4.0], abs=1e-5)
    assert signs.loc[2, ["lat", "lon"]].tolist() == alone


def test_a_posts_correlated_covariances_and_the_antimeridian():
    # two members with cov_en: own parts (less k g^2 = 0) [[2, 1], [1, 2]] and [[2, -1],
    # [-1, 2]], 2 m apart east: their inverses are [[2, -1], [-1, 2]] / 3 and [[2, 1], [1, 2]]
    # / 3, summing to [[4, 0], [0, 4]] / 3; the weighted sum is (0, 0) + [[2, 1], [1, 2]] (2,
    # 0) / 3 = (4, 2) / 3, so the centre is (1, 0.5). A post astride 180 degrees stays a
    # longitude in [-180, 180].
    params = InventoryParams(gps_sigma_m=0.0, ellipse_scale=1.0)
    signs = _signs(pd.DataFrame(), {1: (0, 0), 2: (2, 0)})
    signs["post_id"] = [0, 0]
    signs["cov_ee_m2"] = [2.0, 2.0]
    signs["cov_en_m2"] = [1.0, -1.0]
    signs["cov_nn_m2"] = [2.0, 2.0]
    share_post_positions(signs, params)
    lat, lon = local_en_inverse(LAT0, LON0, 1.0, 0.5)
    assert signs["lat"].tolist() == pytest.approx([float(lat)] * 2, abs=1e-9)
    assert signs["lon"].tolist() == pytest.approx([float(lon)] * 2, abs=1e-9)
    astride = pd.DataFrame({"sign_id": [1, 2], "segment": "seg", "lat": [10.0, 10.0],
                            "lon": [179.999999, -179.999992], "post_id": [0, 0],
                            "cov_ee_m2": [1.0, 1.0], "cov_en_m2": [0.0, 0.0],
                            "cov_nn_m2": [1.0, 1.0]})  # fmt: skip
    share_post_positions(astride, params)
    assert (astride["lon"].abs() <= 180.0).all()
    assert astride["lon"].iloc[0] == astride["lon"].iloc[1]


def test_add_inventory_on_no_signs_adds_the_columns():
    out = add_inventory(pd.DataFrame(), pd.DataFrame({"sign_id": pd.Series(dtype=np.int64)}))
    assert set(INVENTORY_COLUMNS) <= set(out.columns)


def test_condense_writes_every_inventory_column(make_track):
    # the sign 4 m west of a northbound path: on its left
    tracks = make_track([(0, 0), (0, 8), (0, 16)], (-4, 40), labels=["A", "B", "A"])
    result = condense(tracks, CondenseConfig(sign_filter="none"))
    signs = result.table
    assert set(INVENTORY_COLUMNS) <= set(signs.columns)
    row = signs.iloc[0]
    assert (row["label"], row["label_runner_up"], row["side"]) == ("A", "B", "left")
    assert row["cov_ee_m2"] > 0 and row["cov_nn_m2"] > 0
    assert (row["post_id"], row["slot"]) == (0, 0)


def test_the_shipped_parameters_load_and_a_bad_file_is_named(tmp_path):
    assert load_inventory().ellipse_scale > 0
    bad = tmp_path / "inventory.json"
    bad.write_text(json.dumps({"kind": "confidence", "params": {}}))
    with pytest.raises(ModelError, match="inventory"):
        load_inventory(bad)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("post_max_against", 1.5, r"post_max_against must be a share in \[0, 1\], got 1.5"),
        ("post_max_against", -0.1, "post_max_against must be a finite number >= 0, got -0.1"),
        ("post_radius_m", float("nan"), "post_radius_m must be a finite number >= 0, got nan"),
        ("post_max_drift", -0.2, "post_max_drift must be a finite number >= 0, got -0.2"),
        ("post_min_shared", 1.25, r"post_min_shared must be a share in \[0, 1\], got 1.25"),
        (
            "post_min_together_unakin",
            1.5,
            r"post_min_together_unakin must be a share in \[0, 1\], got 1.5",
        ),
    ],
)
def test_parameters_out_of_range_are_refused_naming_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        InventoryParams(**{field: value})
