"""What the other survey saw: its sightings undo a removal, an addition or a replacement."""

from __future__ import annotations

from dataclasses import replace

import pandas as pd
import pytest
from changes_tables import at, signs

from signhunter.changes.config import ChangesConfig
from signhunter.changes.coverage import detections_in
from signhunter.changes.stage import detect_changes
from signhunter.errors import ConfigError
from signhunter.tables import write_table

CFG = ChangesConfig(evidence_m=5.0, evidence_score=0.1)


def sightings(*rows, threshold=0.1):
    """(frame, label, east, north, det_score x sign_score) boxes as a sightings table."""
    out = []
    for frame, label, east, north, score in rows:
        lat, lon = at(east, north)
        out.append({"segment": "seg_000", "frame": frame, "label": label, "lat": lat,
                    "lon": lon, "det_score": score, "sign_score": 1.0})  # fmt: skip
    table = pd.DataFrame(out)
    table.attrs["signhunter"] = {"score_threshold": threshold}
    return table


def changes(old, new, cfg=CFG, **kw):
    return detect_changes(signs(old), signs(new), cfg, **kw)


def test_a_replacement_whose_old_label_the_new_survey_still_boxed_is_split():
    # old survey mapped the R1-1 of a post, the new one its D3-1 (0.5 m off): a replacement
    # by position. The new survey boxed an R1-1 there (2 m off, under the cut): the post
    # still holds it, so the pair is two signs each survey mapped one of. Split, each is
    # judged alone: the R1-1 the new survey saw is unconfirmed; the D3-1, of which the old
    # survey's sightings (none given) say nothing, is added
    old, new = [(0, "R1-1", 0, 0)], [(10, "D3-1", 0.5, 0)]
    assert changes(old, new).table["change"].tolist() == ["replaced"]
    r = changes(old, new, new_detections=sightings((3, "R1-1", 2, 0, 0.3)))
    t = r.table
    assert t["change"].tolist() == ["unconfirmed", "added"]
    assert t["old_sign_id"].tolist()[0] == 0 and pd.isna(t["new_sign_id"].iloc[0])
    assert pd.isna(t["old_sign_id"].iloc[1]) and t["new_sign_id"].tolist()[1] == 10
    assert t["new_label"].tolist()[1] == "D3-1" and pd.isna(t["old_label"].iloc[1])
    # each row is mapped where its own sign is; the pair's own columns are gone
    assert (t["lat"].iloc[0], t["lon"].iloc[0]) == (t["old_lat"].iloc[0], t["old_lon"].iloc[0])
    assert (t["lat"].iloc[1], t["lon"].iloc[1]) == (t["new_lat"].iloc[1], t["new_lon"].iloc[1])
    assert t["distance_m"].isna().all() and t["d2"].isna().all()
    assert r.summary.counts["replaced"] == 0
    # the other way: the old survey had boxed a D3-1 there, so the new D3-1 is unconfirmed
    # and the R1-1, which the new survey's sightings (none given) do not hold, removed
    r = changes(old, new, old_detections=sightings((1, "D3-1", 1, 0, 0.2)))
    assert r.table["change"].tolist() == ["removed", "unconfirmed"]
    # both seen again: two unconfirmed signs
    both = {"old_detections": sightings((1, "D3-1", 1, 0, 0.2)),
            "new_detections": sightings((3, "R1-1", 2, 0, 0.3))}  # fmt: skip
    assert changes(old, new, **both).table["change"].tolist() == ["unconfirmed", "unconfirmed"]


def test_a_replacement_stands_where_the_sightings_say_nothing_against_it():
    old, new = [(0, "R1-1", 0, 0)], [(10, "D3-1", 0.5, 0)]
    for dets, cfg in (
        (sightings((3, "R2-1", 2, 0, 0.3)), CFG),  # another series (R2), not the old label
        (sightings((3, "R1-1", 6, 0, 0.3)), CFG),  # 6 m off > evidence_m 5
        (sightings((3, "R1-1", 2, 0, 0.05)), CFG),  # 0.05 < evidence_score 0.1
        (sightings((3, "D3-1", 0.5, 0, 0.9)), CFG),  # the new label itself, in the new survey
        (sightings((3, "R1-1", 2, 0, 0.3)), replace(CFG, evidence_m=0.0)),  # off
    ):
        r = changes(old, new, cfg, new_detections=dets)
        assert r.table["change"].tolist() == ["replaced"], dets


def test_a_label_change_within_one_look_is_no_replacement_and_is_not_tested():
    # R2-1 and R2-2 at one place: codes of one look (series R2) are what a reading confuses,
    # so by default the change is not trusted and the pair is one unchanged sign. Trusted
    # (look_alike_changes), it is a replacement the sightings cannot judge: each survey's own
    # boxes of its sign have the other's look, so it is not split
    old, new = [(0, "R2-1", 0, 0)], [(10, "R2-2", 0.5, 0)]
    both = {"old_detections": sightings((1, "R2-1", 0, 0, 0.9)),
            "new_detections": sightings((3, "R2-2", 0.5, 0, 0.9))}  # fmt: skip
    assert changes(old, new, **both).table["change"].tolist() == ["unchanged"]
    trusted = replace(CFG, look_alike_changes=True)
    assert changes(old, new, trusted, **both).table["change"].tolist() == ["replaced"]


def test_the_evidence_reads_the_boxes_down_to_evidence_score():
    # a removed D10-2 (and a W1-1 added 300 m on): the new survey boxed a D10-3 at the
    # D10-2's place scoring 0.3 (det x sign)
    old, new = [(0, "D10-2", 0, 0)], [(10, "W1-1", 300, 0)]
    dets = sightings((5, "D10-3", 1, 0, 0.3))

    def removal(cfg=CFG, table=dets):
        t = changes(old, new, cfg, new_detections=table).table
        return t.loc[t["old_sign_id"] == 0, "change"].item()

    high = replace(CFG, evidence_score=0.5)
    assert (removal(), removal(high)) == ("unconfirmed", "removed")
    # a one-stage table: its score; a table with no score column is read whole
    one = dets.drop(columns=["det_score", "sign_score"]).assign(score=0.3)
    assert removal(high, one) == "removed"
    assert removal(high, dets.drop(columns=["det_score", "sign_score"])) == "unconfirmed"
    # the summary says how low the boxes it read went: the table's own cut where higher
    r = changes(old, new, new_detections=sightings((5, "D10-3", 1, 0, 0.6), threshold=0.5))
    assert r.summary.evidence == {"new": 0.5}
    assert changes(old, new, new_detections=dets).summary.evidence == {"new": 0.1}


def test_a_run_folder_is_read_by_its_sightings_where_it_has_them(tmp_path):
    dets = sightings((5, "D10-3", 1, 0, 0.6), threshold=0.5)
    low = sightings((5, "D10-3", 1, 0, 0.6), (6, "D10-3", 1, 0, 0.2))
    assert detections_in(tmp_path) is None
    for table, name in ((dets, "detections.parquet"), (low, "sightings.parquet")):
        full = table.assign(
            detection_id=range(len(table)), image="i.jpg", camera_lat=0.0, camera_lon=0.0,
            camera_heading=0.0, x1=0.0, y1=0.0, x2=1.0, y2=1.0, score=table["det_score"],
            forward_m=1.0, left_m=0.0,
        )  # fmt: skip
        write_table(full, tmp_path / name, "detections", metadata=table.attrs["signhunter"])
        assert len(detections_in(tmp_path)) == len(table)  # the sightings once written


@pytest.mark.parametrize("bad", [-0.1, 1.5, True])
def test_a_bad_evidence_score_is_refused(bad):
    with pytest.raises(ConfigError, match="evidence_score must be in"):
        ChangesConfig(evidence_score=bad)
    with pytest.raises(ConfigError, match="look_alike_changes must be true or false"):
        ChangesConfig(look_alike_changes="yes")


def test_sightings_of_another_pass_than_the_detections_are_not_read(tmp_path):
    # detections made again with another model beside an older run's sightings: the folder is
    # read by its detections
    low = sightings((5, "D10-3", 1, 0, 0.6), (6, "D10-3", 1, 0, 0.2))
    dets = sightings((5, "D10-3", 1, 0, 0.6), threshold=0.5)
    for table, name, model in ((dets, "detections.parquet", "b"), (low, "sightings.parquet", "a")):
        full = table.assign(
            detection_id=range(len(table)), image="i.jpg", camera_lat=0.0, camera_lon=0.0,
            camera_heading=0.0, x1=0.0, y1=0.0, x2=1.0, y2=1.0, score=table["det_score"],
            forward_m=1.0, left_m=0.0,
        )  # fmt: skip
        meta = dict(table.attrs["signhunter"], model_sha256=model)
        write_table(full, tmp_path / name, "detections", metadata=meta)
    assert len(detections_in(tmp_path)) == 1  # the detections: another model's
