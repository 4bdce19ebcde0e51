"""The true changes of a hand-made yearly truth, and a changes table scored against it."""

from __future__ import annotations

import pandas as pd
import pytest
from changes_tables import NEW, OLD, at, signs, truth_world

from signhunter.changes.scoring import score_changes
from signhunter.changes.stage import detect_changes
from signhunter.changes.truth import ViewGeometry, read_truth_poses, true_changes


def test_true_changes_by_hand():
    t = true_changes(truth_world(), 2012, 2013)
    got = dict(zip(t["post_id"], zip(t["change"], t["observable"], strict=True), strict=True))
    assert got == {
        0: ("unchanged", True),
        1: ("moved", True),  # 100 -> 121 m: 21 m
        2: ("replaced", True),
        3: ("removed", True),  # boxed in 2012
        4: ("added", True),
        5: ("unchanged", False),  # never boxed in 2013
    }
    assert t.loc[t["post_id"] == 1, "distance_m"].item() == pytest.approx(21.0, abs=1e-6)


def test_a_perfect_prediction_scores_one():
    r = detect_changes(signs(OLD), signs(NEW))
    m = score_changes(r.table, truth_world(), 2012, 2013, radius_m=15.0)
    for kind in ("unchanged", "moved", "replaced", "added", "removed"):
        s = m["per_type"][kind]
        assert (s["right"], s["wrong"], s["truth"], s["found"]) == (1, 0, 1, 1), kind
        assert s["precision"] == 1.0 and s["recall"] == 1.0 and s["f1"] == 1.0
    assert m["unobservable"]["unchanged"] == 1
    assert m["confusion"]["moved"]["moved"] == 1


def test_wrong_predictions_by_hand():
    # 2013 as predicted: the moved W1-1 missed (not detected), the R3-1 read as R2-1 (so the
    # replacement is called unchanged), a false sign at 700 m, and a sign at the unobservable
    # post 5 detected in 2013
    new = signs([(10, "R1-1", 3, 0), (12, "R2-1", 200.5, 0.5), (13, "M1-1", 500, 0),
                 (14, "W3-1", 701, 0)])  # fmt: skip
    old = signs(OLD + [(4, "W3-1", 400, 0)])
    m = score_changes(detect_changes(old, new).table, truth_world(), 2012, 2013, 15.0)
    p = m["per_type"]
    # unchanged: R1-1 right; R2-1 -> R2-1 names post 2 (replaced): wrong. precision 1/2;
    # truth 1 (post 0; post 5 is unobservable), found 1: recall 1
    assert (p["unchanged"]["right"], p["unchanged"]["wrong"]) == (1, 1)
    assert p["unchanged"]["precision"] == 0.5 and p["unchanged"]["recall"] == 1.0
    # removed: D3-1 right; W1-1 (post 1, moved) wrong; W3-1 old (post 5, unchanged but not
    # boxed in 2013) ignored. precision 1 / 2
    assert (p["removed"]["right"], p["removed"]["wrong"], p["removed"]["ignored"]) == (1, 1, 1)
    assert p["removed"]["precision"] == 0.5 and p["removed"]["recall"] == 1.0
    # added: M1-1 right; W3-1 at 701 m matches no truth sign: wrong
    assert (p["added"]["right"], p["added"]["wrong"]) == (1, 1)
    # moved and replaced: nothing predicted, one each in the truth
    assert p["moved"]["precision"] is None and p["moved"]["recall"] == 0.0
    assert p["replaced"]["found"] == 0 and p["replaced"]["truth"] == 1
    assert p["replaced"]["f1"] is None
    assert m["confusion"]["replaced"]["unchanged"] == 1
    assert m["confusion"]["moved"]["removed"] == 1  # its old sign called removed, no new one


def test_a_pair_of_two_physical_signs_is_wrong():
    # the old D3-1 (post 3, removed) and a new D3-1 at the added post 4's place, 20 m off
    old = signs([(3, "D3-1", 300, 0)])
    new = signs([(13, "D3-1", 320, 0)])
    truth = truth_world()
    truth = pd.concat([truth, truth[truth["post_id"] == 4].assign(label="D3-1")])
    truth = truth[~((truth["post_id"] == 4) & (truth["label"] == "M1-1"))]
    truth.loc[truth["post_id"] == 4, ["lat", "lon"]] = new[["lat", "lon"]].to_numpy()
    m = score_changes(detect_changes(old, new).table, truth, 2012, 2013, 15.0)
    assert m["per_type"]["moved"]["wrong"] == 1
    assert m["confusion"]["removed"]["mispaired"] == 1
    assert m["confusion"]["added"]["mispaired"] == 1


def test_an_unconfirmed_sign_makes_no_claim():
    # the removed D3-1 (post 3) called unconfirmed instead: removed has no prediction left
    # (precision None), its truth is not found (recall 0), and it is counted apart
    r = detect_changes(signs(OLD), signs(NEW))
    table = r.table.copy()
    table.loc[table["change"] == "removed", "change"] = "unconfirmed"
    m = score_changes(table, truth_world(), 2012, 2013, radius_m=15.0)
    removed = m["per_type"]["removed"]
    assert (removed["predicted"], removed["precision"], removed["recall"]) == (0, None, 0.0)
    assert m["unconfirmed"] == 1 and m["unsurveyed"] == 0
    assert m["confusion"]["removed"]["unconfirmed"] == 1


def poses(year, *cams):
    """(east, north, heading) true camera poses of one year on the road seg_000."""
    rows = []
    for k, (east, north, heading) in enumerate(cams):
        lat, lon = at(east, north)
        rows.append({"segment": f"{year}/seg_000", "road": "seg_000", "year": year, "frame": k,
                     "true_lat": lat, "true_lon": lon, "true_heading": heading})  # fmt: skip
    return pd.DataFrame(rows)


def test_a_removal_is_observable_only_where_the_new_camera_passed_the_place():
    # the removed D3-1 stands at 300 m east. A 2013 camera at 250 m heading east has it 50 m
    # ahead, straight on: observable. One at 350 m heading east has it behind; one at 150 m
    # has it 150 m ahead, beyond the annotation's 100 m; one at 250 m heading north has it
    # 90 degrees aside, outside the 32.5 degree half field of view: not observable
    truth = truth_world()

    def removed(cams, facing=float("nan")):
        t = truth.assign(facing_deg=facing)
        events = true_changes(t, 2012, 2013, poses(2013, *cams), ViewGeometry())
        return bool(events.loc[events["post_id"] == 3, "observable"].item())

    assert removed([(250, 0, 90.0)])
    assert not removed([(350, 0, 90.0)])
    assert not removed([(150, 0, 90.0)])
    assert not removed([(250, 0, 0.0)])
    assert removed([(350, 0, 90.0), (250, 0, 90.0)])  # any frame will do
    # the sign's face: turned west (270) it faces the camera 50 m west of it; turned east
    # (90) the camera sees its back (180 degrees > max_facing_deg 70); north (0): 90 > 70
    assert removed([(250, 0, 90.0)], facing=270.0)
    assert not removed([(250, 0, 90.0)], facing=90.0)
    assert not removed([(250, 0, 90.0)], facing=0.0)


def test_an_addition_is_observable_only_where_the_old_camera_passed_the_place():
    # the added M1-1 stands at 501 m: a 2012 camera at 480 m heading east saw its place
    events = true_changes(truth_world(), 2012, 2013, poses(2012, (480, 0, 90.0)))
    assert events.loc[events["post_id"] == 4, "observable"].item()
    events = true_changes(truth_world(), 2012, 2013, poses(2012, (520, 0, 90.0)))
    assert not events.loc[events["post_id"] == 4, "observable"].item()
    # the pairs ask only the boxing, as without poses
    assert events.loc[events["post_id"] == 0, "observable"].item()


def test_the_view_geometry_is_the_worlds(tmp_path):
    import json

    (tmp_path / "synth.json").write_text(json.dumps({"config": {"hfov_deg": 90.0, "seed": 1}}))
    assert ViewGeometry.of_world(tmp_path) == ViewGeometry(hfov_deg=90.0)
    assert ViewGeometry.of_world(tmp_path / "nothing") == ViewGeometry()
    assert read_truth_poses(tmp_path) is None  # a world without truth/poses.parquet
