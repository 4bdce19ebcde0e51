"""The changes stage on hand-made pairs of signs tables: every change type, the gates, the
uncertainty with and without covariance columns, roads, bad input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from changes_tables import NEW, OLD, at, signs

from signhunter.changes.config import ChangesConfig
from signhunter.changes.pairing import sign_covariances
from signhunter.changes.stage import detect_changes, road_of, survey_year
from signhunter.errors import ConfigError, InputError, SchemaError


def by_old(result):
    t = result.table
    return {int(r.old_sign_id): r for r in t[t["old_sign_id"].notna()].itertuples()}


SIGMA2 = ChangesConfig(sigma_m=2.0)  # the hand arithmetic's sigma (the default is 3 m)


def test_every_change_type_by_hand():
    # sigma 2 m each (no covariance columns): the difference of two positions has variance
    # 2 * 2^2 = 8 m^2 per axis; chi2(2 dof, 0.99) = -2 ln(0.01) = 9.2103
    r = detect_changes(signs(OLD), signs(NEW), SIGMA2)
    old = by_old(r)
    # 3 m: d2 = 3^2 / 8 = 1.125 <= 9.21: unchanged, distance 3
    assert old[0].change == "unchanged" and old[0].new_sign_id == 10
    assert old[0].d2 == pytest.approx(9 / 8)
    assert old[0].distance_m == pytest.approx(3.0, abs=1e-6)
    # 20 m, same label, inside the 25 m gate: d2 = 400 / 8 = 50 > 9.21: moved by 20 m
    assert old[1].change == "moved" and old[1].new_sign_id == 11
    assert old[1].d2 == pytest.approx(50.0)
    assert old[1].distance_m == pytest.approx(20.0, abs=1e-6)
    # another label 0.71 m away: d2 = (0.25 + 0.25) / 8 = 0.0625: replaced
    assert old[2].change == "replaced" and (old[2].old_label, old[2].new_label) == ("R2-1", "R3-1")
    assert old[2].d2 == pytest.approx(0.0625)
    # D3-1 has no partner: removed (mapped at its old place); M1-1 (new) added
    assert old[3].change == "removed" and math.isnan(old[3].distance_m)
    added = r.table[r.table["change"] == "added"]
    assert added["new_sign_id"].tolist() == [13]
    assert r.summary.counts == {
        "unchanged": 1,
        "moved": 1,
        "replaced": 1,
        "added": 1,
        "removed": 1,
        "unsurveyed": 0,
        "unconfirmed": 0,
    }
    assert r.summary.threshold == pytest.approx(-2 * math.log(0.01))
    # the table maps a removed sign at its old position, the others at the new one
    row = old[3]
    assert (row.lat, row.lon) == (row.old_lat, row.old_lon)
    assert (old[1].lat, old[1].lon) == (old[1].new_lat, old[1].new_lon)


def test_beyond_the_gate_is_removed_and_added():
    r = detect_changes(signs([(0, "W1-1", 0, 0)]), signs([(1, "W1-1", 26, 0)]))
    assert sorted(r.table["change"]) == ["added", "removed"]
    r = detect_changes(
        signs([(0, "W1-1", 0, 0)]), signs([(1, "W1-1", 26, 0)]), ChangesConfig(gate_m=30)
    )
    assert r.table["change"].tolist() == ["moved"]


def test_another_label_not_at_the_same_place_is_not_replaced():
    # 10 m and another label: d2 = 100 / 8 = 12.5 > 9.21: two signs, removed and added
    r = detect_changes(signs([(0, "R2-1", 0, 0)]), signs([(1, "R3-1", 10, 0)]), SIGMA2)
    assert sorted(r.table["change"]) == ["added", "removed"]


def test_the_same_label_wins_over_a_nearer_replacement():
    # old R1-1 at 0; new R2-1 at 0.5 m and R1-1 at 2 m. Same label: cost 4 / 8 = 0.5;
    # other label: 0.25 / 8 + 9.21. The R1-1 pair wins, the R2-1 is added.
    r = detect_changes(signs([(0, "R1-1", 0, 0)]), signs([(1, "R2-1", 0.5, 0), (2, "R1-1", 2, 0)]))
    pairs = r.table[r.table["change"] == "unchanged"]
    assert pairs["new_sign_id"].tolist() == [2]
    assert r.table.loc[r.table["change"] == "added", "new_sign_id"].tolist() == [1]


def test_covariance_columns_decide_the_test():
    # 3 m east apart. With a covariance of 0.25 m^2 per axis in each table and no floor:
    # S = 0.5 m^2 per axis, d2 = 9 / 0.5 = 18 > 9.21: moved. With the default floor of 1.5 m:
    # S = 2 (0.25 + 2.25) = 5, d2 = 9 / 5: unchanged.
    cov = {"cov_ee_m2": [0.25], "cov_en_m2": [0.0], "cov_nn_m2": [0.25]}
    old, new = signs([(0, "R1-1", 0, 0)], **cov), signs([(1, "R1-1", 3, 0)], **cov)
    floored = detect_changes(old, new).table.iloc[0]
    assert (floored.change, floored.d2) == ("unchanged", pytest.approx(9 / 5))
    no_floor = ChangesConfig(floor_m=0.0)
    r = detect_changes(old, new, no_floor)
    assert r.table["change"].tolist() == ["moved"]
    assert r.table["d2"].iloc[0] == pytest.approx(18.0)
    assert r.summary.uncertainty == {"covariance": 2, "spread": 0, "constant": 0}
    assert not r.summary.fallback and r.summary.missing_columns == []
    # an elongated covariance along east (ee 8, nn 0.25 each): 3 m east is d2 = 9 / 16, 3 m
    # north is d2 = 9 / 0.5 = 18
    cov = {"cov_ee_m2": [8.0], "cov_en_m2": [0.0], "cov_nn_m2": [0.25]}
    old = signs([(0, "R1-1", 0, 0)], **cov)
    east = detect_changes(old, signs([(1, "R1-1", 3, 0)], **cov), no_floor).table.iloc[0]
    north = detect_changes(old, signs([(1, "R1-1", 0, 3)], **cov), no_floor).table.iloc[0]
    assert (east.change, east.d2) == ("unchanged", pytest.approx(9 / 16))
    assert (north.change, north.d2) == ("moved", pytest.approx(18.0))


def test_an_unchanged_sign_gets_the_two_surveys_fused_position():
    # 3 m east apart, no floor; the old sign's covariance 1 m^2 per axis, the new one's 3: the
    # fused east is (0 / 1 + 3 / 3) / (1 / 1 + 1 / 3) = 0.75 m, north 0, and the sign is mapped
    # there. A moved pair has none.
    old = signs([(0, "R1-1", 0, 0)], cov_ee_m2=[1.0], cov_en_m2=[0.0], cov_nn_m2=[1.0])
    new = signs([(1, "R1-1", 3, 0)], cov_ee_m2=[3.0], cov_en_m2=[0.0], cov_nn_m2=[3.0])
    row = detect_changes(old, new, ChangesConfig(floor_m=0.0)).table.iloc[0]
    assert row.change == "unchanged"
    lat, lon = at(0.75, 0.0)
    assert (row.fused_lat, row.fused_lon) == (
        pytest.approx(lat, abs=1e-12),
        pytest.approx(lon, abs=1e-12),
    )
    assert (row.lat, row.lon) == (row.fused_lat, row.fused_lon)  # mapped there
    moved = detect_changes(signs(OLD), signs(NEW), SIGMA2).table
    moved = moved[moved["change"] != "unchanged"]
    assert moved["fused_lat"].isna().all() and moved["fused_lon"].isna().all()


def test_the_fused_position_is_not_moved_by_the_survey_offset():
    # three pairs 3 m east apart shift the new survey back by 3 m (the road's offset), so each
    # pair is unchanged at 0 m; the fused position is still the mean of the two surveys' own
    # positions, 1.5 m east of each old one (equal covariances)
    cov = {"cov_ee_m2": [1.0] * 3, "cov_en_m2": [0.0] * 3, "cov_nn_m2": [1.0] * 3}
    old = signs([(0, "R1-1", 0, 0), (1, "W1-1", 40, 0), (2, "D3-1", 80, 0)], **cov)
    new = signs([(10, "R1-1", 3, 0), (11, "W1-1", 43, 0), (12, "D3-1", 83, 0)], **cov)
    r = detect_changes(old, new, ChangesConfig(floor_m=0.0))
    assert r.summary.shifts["seg_000"]["east_m"] == pytest.approx(3.0, abs=1e-6)
    t = r.table.sort_values("old_sign_id")
    assert t["distance_m"].tolist() == pytest.approx([0.0] * 3, abs=1e-6)
    for east, row in zip((1.5, 41.5, 81.5), t.itertuples(), strict=True):
        lat, lon = at(east, 0.0)
        assert (row.fused_lat, row.fused_lon) == (pytest.approx(lat, abs=1e-12),
                                                  pytest.approx(lon, abs=1e-12))  # fmt: skip


def test_fallback_without_covariance_is_said():
    r = detect_changes(signs(OLD), signs(NEW))
    assert r.summary.fallback
    assert r.summary.missing_columns == ["cov_ee_m2", "cov_en_m2", "cov_nn_m2"]
    assert r.summary.uncertainty == {"covariance": 0, "spread": 0, "constant": 8}


def test_spread_grows_the_sigma():
    # spread 4 m over 4 views: variance 2^2 + 4^2 / 4 = 8 m^2 per sign; 16 per axis for the pair
    df = signs([(0, "R1-1", 0, 0)], spread_m=[4.0], n_views=[4])
    cov, source = sign_covariances(df, 2.0)
    assert cov[0].tolist() == [[8.0, 0.0], [0.0, 8.0]] and source.tolist() == ["spread"]
    new = signs([(1, "R1-1", 12, 0)], spread_m=[4.0], n_views=[4])
    row = detect_changes(df, new, SIGMA2).table.iloc[0]
    assert row.d2 == pytest.approx(144 / 16) and row.change == "unchanged"  # 9.0 <= 9.21


def test_a_bad_covariance_row_falls_back():
    cov = {"cov_ee_m2": [np.nan], "cov_en_m2": [0.0], "cov_nn_m2": [1.0]}
    _, source = sign_covariances(signs([(0, "R1-1", 0, 0)], **cov), 2.0)
    assert source.tolist() == ["constant"]
    cov = {"cov_ee_m2": [1.0], "cov_en_m2": [2.0], "cov_nn_m2": [1.0]}  # not positive definite
    _, source = sign_covariances(signs([(0, "R1-1", 0, 0)], **cov), 2.0)
    assert source.tolist() == ["constant"]


def test_opposite_facing_or_side_is_never_paired():
    old = signs([(0, "R1-1", 0, 0)], facing_deg=[10.0])
    new = signs([(1, "R1-1", 1, 0)], facing_deg=[190.0])
    assert sorted(detect_changes(old, new).table["change"]) == ["added", "removed"]
    new = signs([(1, "R1-1", 1, 0)], facing_deg=[60.0])  # 50 degrees apart: one sign
    assert detect_changes(old, new).table["change"].tolist() == ["unchanged"]
    old, new = signs([(0, "R1-1", 0, 0)], side=["left"]), signs([(1, "R1-1", 1, 0)], side=["right"])
    assert sorted(detect_changes(old, new).table["change"]) == ["added", "removed"]
    new = signs([(1, "R1-1", 1, 0)], side=["unknown"])
    assert detect_changes(old, new).table["change"].tolist() == ["unchanged"]
    # where both have a facing, it decides: sides left/right but faces 3 degrees apart
    old = signs([(0, "R1-1", 0, 0)], side=["left"], facing_deg=[118.0])
    new = signs([(1, "R1-1", 1, 0)], side=["right"], facing_deg=[121.0])
    assert detect_changes(old, new).table["change"].tolist() == ["unchanged"]


def test_a_doubtful_label_is_no_replacement():
    old = signs([(0, "R2-1", 0, 0)], label_score=[0.9])
    new = signs([(1, "R3-1", 0.5, 0)], label_score=[0.3])
    assert detect_changes(old, new).table["change"].tolist() == ["unchanged"]
    new = signs([(1, "R3-1", 0.5, 0)], label_score=[0.8])
    assert detect_changes(old, new).table["change"].tolist() == ["replaced"]


def test_a_label_change_trusted_by_the_label_confidence():
    # both votes unanimous (share 1), but the new sign's label is a guess (confidence 0.3)
    old = signs([(0, "R2-1", 0, 0)], label_score=[1.0], label_confidence=[0.95])
    new = signs([(1, "R3-1", 0.5, 0)], label_score=[1.0], label_confidence=[0.3])
    by = ChangesConfig(label_trust="label_confidence")
    assert detect_changes(old, new).table["change"].tolist() == ["replaced"]  # by the share
    assert detect_changes(old, new, by).table["change"].tolist() == ["unchanged"]
    # at a cut of 0.2 the guess is trusted again
    cut = replace(by, min_label_score=0.2)
    assert detect_changes(old, new, cut).table["change"].tolist() == ["replaced"]
    # an older table without the column is read by its share (1.0: trusted)
    older = new.drop(columns="label_confidence")
    assert detect_changes(old, older, by).table["change"].tolist() == ["replaced"]
    with pytest.raises(ConfigError, match="expected one of label_score, label_confidence"):
        ChangesConfig(label_trust="votes")
    with pytest.raises(ConfigError, match="min_label_score must be in"):
        ChangesConfig(min_label_score=1.5)


def test_alignment_removes_a_survey_offset():
    # every sign of the new survey 5 m east: with alignment (3 pairs, median shift 5 m) all
    # are unchanged, without it all are moved (d2 = 25 / 8 = 3.1 at sigma 2 is unchanged, so
    # take sigma 1: d2 = 25 / 2 = 12.5)
    items = [(i, "R1-1", 100.0 * i, 0.0) for i in range(4)]
    shifted = [(10 + i, "R1-1", 100.0 * i + 5.0, 0.0) for i in range(4)]
    aligned = detect_changes(signs(items), signs(shifted), ChangesConfig(sigma_m=1.0))
    assert aligned.table["change"].tolist() == ["unchanged"] * 4
    assert aligned.summary.shifts["seg_000"]["east_m"] == pytest.approx(5.0, abs=0.05)
    assert aligned.table["distance_m"].max() < 0.05
    raw = detect_changes(signs(items), signs(shifted), ChangesConfig(sigma_m=1.0, align=False))
    assert raw.table["change"].tolist() == ["moved"] * 4 and raw.summary.shifts == {}


def test_roads_pair_by_name_without_the_year():
    assert road_of("2013/seg_000") == "seg_000" and road_of("seg_000") == "seg_000"
    assert road_of("north/seg_000") == "north/seg_000"
    old = signs([(0, "R1-1", 0, 0)], segment="2012/seg_000")
    new = signs([(1, "R1-1", 1, 0)], segment="2013/seg_000")
    r = detect_changes(old, new)
    assert r.table["segment"].tolist() == ["seg_000"]
    assert (r.summary.old_year, r.summary.new_year) == (2012, 2013)
    assert survey_year(signs([(0, "R1-1", 0, 0)])) is None


def test_signs_of_different_roads_are_never_paired():
    old = signs([(0, "R1-1", 0, 0), (3, "W1-1", 0, 0)]).assign(segment=["seg_000", "seg_002"])
    both = signs([(1, "R1-1", 0, 0), (2, "R1-1", 0, 0)]).assign(segment=["seg_000", "seg_001"])
    r = detect_changes(old, both)
    assert r.table[["segment", "change"]].values.tolist() == [["seg_000", "unchanged"]]
    assert r.summary.roads_only_old == ["seg_002"] and r.summary.roads_only_new == ["seg_001"]


def test_a_road_surveyed_without_signs_loses_them_all():
    new = signs([(9, "R1-1", 0, 0)], segment="seg_001")
    new.attrs["signhunter"] = {"segments": {"seg_000": "/data/2013/seg_000", "seg_001": "/x"}}
    r = detect_changes(signs(OLD), new)
    assert r.summary.counts["removed"] == 4 and r.summary.roads == ["seg_000"]


def test_no_road_in_common_is_one_line():
    with pytest.raises(InputError, match="no road in common") as err:
        detect_changes(signs(OLD), signs(NEW, segment="seg_009"), old_source="a.parquet")
    assert "\n" not in str(err.value) and str(err.value).startswith("a.parquet: ")


def test_missing_required_columns_are_named():
    with pytest.raises(SchemaError, match="label") as err:
        detect_changes(signs(OLD).drop(columns=["label"]), signs(NEW), old_source="old.parquet")
    assert "old.parquet" in str(err.value)


@pytest.mark.parametrize(
    "bad", [{"level": 1.0}, {"sigma_m": 0}, {"gate_m": float("nan")}, {"floor_m": -1}]
)
def test_bad_settings(bad):
    with pytest.raises(ConfigError):
        ChangesConfig(**bad)


def cameras(*poses, segment="seg_000"):
    """(east, north, heading) camera poses as a cameras table."""
    rows = []
    for east, north, heading in poses:
        lat, lon = at(east, north)
        rows.append({"segment": segment, "camera_lat": lat, "camera_lon": lon,
                     "camera_heading": heading})  # fmt: skip
    return pd.DataFrame(rows)


def test_a_sign_the_other_survey_never_saw_is_unsurveyed():
    old, new = signs([(0, "R1-1", 0, 0)]), signs([(1, "W1-1", 300, 0)])
    # the new survey's camera 20 m west of the old sign, heading east: 20 m ahead, 0 m aside,
    # in view: removed. The added W1-1 at 300 m: the old camera at 310 m heading east had it
    # behind (forward -10 m): unsurveyed.
    r = detect_changes(
        old, new, old_cameras=cameras((310, 0, 90.0)), new_cameras=cameras((-20, 0, 90.0))
    )
    assert dict(zip(r.table["old_sign_id"].fillna(-1), r.table["change"], strict=True)) == {
        0: "removed",
        -1: "unsurveyed",
    }
    assert r.summary.counts["unsurveyed"] == 1 and r.summary.coverage == ["old", "new"]
    # 60 m ahead is beyond coverage_m = 50; 20 m ahead but 15 m aside is outside the 32.5
    # degree half field of view (tan 32.5 = 0.64: 12.7 m at 20 m)
    for pose in ((-60, 0, 90.0), (-20, 15, 90.0)):
        r = detect_changes(old, new, new_cameras=cameras(pose))
        assert r.table.loc[r.table["old_sign_id"] == 0, "change"].item() == "unsurveyed"


def sightings(*rows, segment="seg_000"):
    """(frame, label, east, north) detections as a detections table's needed columns."""
    out = []
    for frame, label, east, north in rows:
        lat, lon = at(east, north)
        out.append({"segment": segment, "frame": frame, "label": label, "lat": lat, "lon": lon})
    return pd.DataFrame(out)


def test_a_sign_the_other_survey_detected_but_did_not_map_is_unconfirmed():
    # the old D10-2 at 0 m has no partner in the new map; the new survey detected a D10-3 (one
    # series: a misread mile marker) 3 m east of it in frames 5 and 6: unconfirmed, no claim.
    # The added W1-1 at 300 m: the old survey detected a W1-1 in frame 2, 4 m off: unconfirmed.
    old, new = signs([(0, "D10-2", 0, 0)]), signs([(1, "W1-1", 300, 0)])
    cfg = ChangesConfig(evidence_m=5.0)
    dets_new = sightings((5, "D10-3", 3, 0), (6, "D10-3", 3, 1))
    dets_old = sightings((2, "W1-1", 300, 4))
    r = detect_changes(old, new, cfg, old_detections=dets_old, new_detections=dets_new)
    assert r.table["change"].tolist() == ["unconfirmed", "unconfirmed"]
    assert r.summary.counts["unconfirmed"] == 2
    # two frames needed: one old frame is not enough for the W1-1; three for the D10-2 neither
    two = replace(cfg, evidence_frames=2)
    r = detect_changes(old, new, two, old_detections=dets_old, new_detections=dets_new)
    assert r.table["change"].tolist() == ["unconfirmed", "added"]
    r = detect_changes(old, new, replace(cfg, evidence_frames=3), new_detections=dets_new)
    assert r.table["change"].tolist() == ["removed", "added"]
    # another series (R1-1), or farther than evidence_m (6 m > 5), or the check off: removed
    for dets, c in (
        (sightings((5, "R1-1", 1, 0)), cfg),
        (sightings((5, "D10-3", 6, 0)), cfg),
        (dets_new, ChangesConfig(evidence_m=0.0)),
    ):
        r = detect_changes(old, new, c, new_detections=dets)
        assert r.table.loc[r.table["old_sign_id"] == 0, "change"].item() == "removed"


def test_the_evidence_is_looked_for_past_the_survey_offset():
    # three unchanged pairs shift the new survey 4 m east (the road's offset); a removed
    # R2-1 at 100 m: the new survey's R2-1 detection at 104 m is at its place in the new
    # survey's frame (0 m off), one at 100 m is 4 m off, beyond evidence_m = 2
    base = [(0, "R1-1", 0, 0), (1, "W1-1", 30, 0), (2, "D3-1", 60, 0)]
    old = signs([*base, (3, "R2-1", 100, 0)])
    new = signs([(10 + k, label, e + 4, n) for k, label, e, n in base])
    cfg = ChangesConfig(evidence_m=2.0)
    shifted = detect_changes(old, new, cfg, new_detections=sightings((7, "R2-1", 104, 0)))
    assert shifted.summary.shifts["seg_000"]["east_m"] == pytest.approx(4.0, abs=1e-6)
    assert shifted.table.loc[shifted.table["old_sign_id"] == 3, "change"].item() == "unconfirmed"
    unshifted = detect_changes(old, new, cfg, new_detections=sightings((7, "R2-1", 100, 0)))
    assert unshifted.table.loc[unshifted.table["old_sign_id"] == 3, "change"].item() == "removed"
    # the other way: an added R2-1 at 204 m (new survey's frame) is at 200 m in the old one's;
    # the old survey's detection there confirms it was seen, one at 208 m is 8 m off
    added = signs([(10 + k, label, e + 4, n) for k, label, e, n in base] + [(20, "R2-1", 204, 0)])
    old = signs(base)
    seen = detect_changes(old, added, cfg, old_detections=sightings((2, "R2-1", 200, 0)))
    assert seen.table.loc[seen.table["new_sign_id"] == 20, "change"].item() == "unconfirmed"
    apart = detect_changes(old, added, cfg, old_detections=sightings((2, "R2-1", 208, 0)))
    assert apart.table.loc[apart.table["new_sign_id"] == 20, "change"].item() == "added"


@pytest.mark.parametrize("bad", [{"evidence_m": -1.0}, {"evidence_frames": 0}])
def test_bad_evidence_settings(bad):
    with pytest.raises(ConfigError, match=next(iter(bad))):
        ChangesConfig(**bad)


def test_a_doubtful_sign_makes_no_claim():
    # with min_claim_confidence 0.5: the removed D3-1 scores a confidence of 0.3 < 0.5: it is
    # as likely its survey's false positive as a removal: unconfirmed; at 0.6, or with the
    # check off (the default), removed. The added M1-1 at 0.45: unconfirmed. A table without
    # the column is not checked (the tests above).
    old, new = signs(OLD), signs(NEW)
    old["confidence"] = [0.9, 0.9, 0.9, 0.3]
    new["confidence"] = [0.9, 0.9, 0.9, 0.45]
    claims = replace(SIGMA2, min_claim_confidence=0.5)
    t = detect_changes(old, new, claims).table
    assert t.loc[t["old_label"] == "D3-1", "change"].item() == "unconfirmed"
    assert t.loc[t["new_label"] == "M1-1", "change"].item() == "unconfirmed"
    old["confidence"] = [0.9, 0.9, 0.9, 0.6]
    t = detect_changes(old, new, claims).table
    assert t.loc[t["old_label"] == "D3-1", "change"].item() == "removed"
    assert ChangesConfig().min_claim_confidence == 0.0
    t = detect_changes(old, new, SIGMA2).table
    assert t.loc[t["new_label"] == "M1-1", "change"].item() == "added"
    with pytest.raises(ConfigError, match="min_claim_confidence"):
        ChangesConfig(min_claim_confidence=1.5)
