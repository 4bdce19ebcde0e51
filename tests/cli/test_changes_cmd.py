"""signhunter changes, evaluate-changes and export of a changes table, through the Typer app."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from changes_tables import NEW, OLD, at, signs, truth_world
from typer.testing import CliRunner

from signhunter.cli.app import build_app
from signhunter.tables import read_table, write_table


@pytest.fixture
def tables(tmp_path):
    old, new = tmp_path / "old.parquet", tmp_path / "new.parquet"
    write_table(signs(OLD), old, "signs")
    write_table(signs(NEW), new, "signs")
    return old, new


def invoke(*args):
    return CliRunner().invoke(build_app(), [str(a) for a in args])


def test_changes_writes_the_table_and_counts(tables, tmp_path):
    old, new = tables
    out = tmp_path / "changes.parquet"
    res = invoke("changes", old, new, "-o", out)
    assert res.exit_code == 0, res.output
    assert "1 unchanged, 1 moved, 1 replaced, 1 added, 1 removed" in res.output
    assert "fell back to the default sigma (8 from constant)" in res.output
    df = read_table(out, "changes")
    assert sorted(df["change"]) == ["added", "moved", "removed", "replaced", "unchanged"]
    meta = df.attrs["signhunter"]
    assert meta["stage"] == "changes" and meta["changes"]["level"] == 0.99
    assert meta["old_source"] == str(old)


def test_changes_options_reach_the_stage(tables, tmp_path):
    old, new = tables
    out = tmp_path / "c.parquet"
    res = invoke("changes", old, new, "-o", out, "--gate", "10")  # the 20 m move is split
    assert res.exit_code == 0, res.output
    assert "0 moved" in res.output and "2 added, 2 removed" in res.output
    res = invoke("changes", old, new, "-o", out, "--label-trust", "label_confidence")
    assert res.exit_code == 0, res.output
    changes = read_table(out, "changes").attrs["signhunter"]["changes"]
    assert changes["label_trust"] == "label_confidence" and changes["min_label_score"] == 0.5
    assert changes["look_alike_changes"] is False
    res = invoke("changes", old, new, "-o", out, "--look-alike-changes")
    assert res.exit_code == 0, res.output
    assert read_table(out, "changes").attrs["signhunter"]["changes"]["look_alike_changes"]
    res = invoke("changes", old, new, "-o", out, "--label-trust", "votes")
    assert res.exit_code != 0 and "expected one of label_score, label_confidence" in res.output
    assert "Traceback" not in res.output


def detections(*rows):
    """A detections table: (frame, label, sign east, camera east), all on one east-west road,
    cameras heading east."""
    out = []
    for k, (frame, label, east, cam_east) in enumerate(rows):
        lat, lon = at(east, 0.0)
        c_lat, c_lon = at(cam_east, 0.0)
        out.append(
            {"detection_id": k, "segment": "seg_000", "image": f"JPEGImages/{frame:06d}.jpg",
             "frame": frame, "camera_lat": c_lat, "camera_lon": c_lon, "camera_heading": 90.0,
             "x1": 10.0, "y1": 10.0, "x2": 20.0, "y2": 20.0, "label": label, "score": 0.9,
             "forward_m": float(east - cam_east), "left_m": 0.0, "lat": lat, "lon": lon}
        )  # fmt: skip
    return pd.DataFrame(out)


def test_run_folders_lend_their_detections_for_coverage_and_evidence(tmp_path):
    # the removed D3-1 (300 m): the new survey's camera at 280 m had it in view and detected a
    # D3-1 at 301 m: unconfirmed; with --evidence 0 it is removed. The added M1-1 (500 m):
    # the old camera at 480 m had it in view and detected nothing there: added
    for name, table, dets in (
        ("old", OLD, detections((0, "R1-1", 0, -20), (1, "W3-1", 490, 480))),
        ("new", NEW, detections((3, "D3-1", 301, 280))),
    ):
        (tmp_path / name).mkdir()
        write_table(signs(table), tmp_path / name / "signs.parquet", "signs")
        write_table(dets, tmp_path / name / "detections.parquet", "detections")
    out = tmp_path / "c.parquet"
    res = invoke("changes", tmp_path / "old", tmp_path / "new", "-o", out)
    assert res.exit_code == 0, res.output
    assert "1 unconfirmed" in res.output and "0 removed" in res.output
    df = read_table(out, "changes")
    assert df.loc[df["old_label"] == "D3-1", "change"].item() == "unconfirmed"
    assert df.loc[df["new_label"] == "M1-1", "change"].item() == "added"
    assert df.attrs["signhunter"]["changes"]["evidence_m"] == 10.0
    assert "seen again: the other survey's boxes (down to a score of old 0.1, new 0.1)" in (
        res.output
    )
    for extra in (["--evidence", "0"], ["--evidence-score", "0.95"]):  # the box scores 0.9
        res = invoke("changes", tmp_path / "old", tmp_path / "new", "-o", out, *extra)
        assert res.exit_code == 0, res.output
        changes = read_table(out, "changes")
        assert changes.query("old_label == 'D3-1'")["change"].item() == "removed", extra
    assert changes.attrs["signhunter"]["changes"]["evidence_score"] == 0.95


def test_a_run_folders_camera_path_covers_frames_without_detections(tmp_path):
    # the old D3-1 at 300 m: the new survey detected nothing near it, so its detections'
    # frames never pass it (unsurveyed); its cameras.parquet holds a frame at 280 m heading
    # east, 20 m short of it: removed
    for name, table, dets in (
        ("old", OLD, detections((0, "R1-1", 0, -20), (1, "W3-1", 490, 480))),
        ("new", NEW, detections((3, "R1-1", 3, -20))),
    ):
        (tmp_path / name).mkdir()
        write_table(signs(table), tmp_path / name / "signs.parquet", "signs")
        write_table(dets, tmp_path / name / "detections.parquet", "detections")
    out = tmp_path / "c.parquet"
    args = ("changes", tmp_path / "old", tmp_path / "new", "-o", out)
    assert invoke(*args).exit_code == 0
    assert read_table(out, "changes").query("old_label == 'D3-1'")["change"].item() == "unsurveyed"
    lat, lon = at(280.0, 0.0)
    cams = pd.DataFrame({"segment": ["seg_000"], "image": ["JPEGImages/000009.jpg"],
                         "frame": [9], "camera_lat": [lat], "camera_lon": [lon],
                         "camera_heading": [90.0], "width": [1920], "height": [1080]})  # fmt: skip
    write_table(cams, tmp_path / "new" / "cameras.parquet", "frames")
    res = invoke(*args)
    assert res.exit_code == 0, res.output
    assert read_table(out, "changes").query("old_label == 'D3-1'")["change"].item() == "removed"


def test_no_road_in_common_is_one_line(tables, tmp_path):
    old, _ = tables
    other = tmp_path / "other.parquet"
    write_table(signs(NEW, segment="seg_009"), other, "signs")
    res = invoke("changes", old, other, "-o", tmp_path / "c.parquet")
    assert res.exit_code == 1
    assert "no road in common" in res.output and len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "c.parquet").exists()


def test_missing_columns_name_the_file(tables, tmp_path):
    old, _ = tables
    bad = tmp_path / "bad.parquet"
    signs(NEW).drop(columns=["label", "score"]).to_parquet(bad)
    res = invoke("changes", old, bad, "-o", tmp_path / "c.parquet")
    assert res.exit_code == 1
    line = res.output.strip()
    assert str(bad) in line and "label, score" in line and len(line.splitlines()) == 1


def test_evaluate_changes_against_a_tiny_truth(tables, tmp_path):
    old, new = tables
    world = tmp_path / "world"
    (world / "truth").mkdir(parents=True)
    write_table(truth_world(), world / "truth" / "signs.parquet", "truth_signs")
    changes = tmp_path / "changes.parquet"
    assert invoke("changes", old, new, "-o", changes).exit_code == 0
    res = invoke("evaluate-changes", changes, "--truth", world, "-o", tmp_path / "m.json")
    assert res.exit_code == 2 and "--years" in res.output  # seg_000 names no year
    res = invoke(
        "evaluate-changes",
        changes,
        "--truth",
        world,
        "--years",
        2012,
        2013,
        "-o",
        tmp_path / "m.json",
    )
    assert res.exit_code == 0, res.output
    m = json.loads((tmp_path / "m.json").read_text())
    assert {k: (v["precision"], v["recall"]) for k, v in m["per_type"].items()} == {
        k: (1.0, 1.0) for k in ("unchanged", "moved", "replaced", "added", "removed")
    }
    assert "replaced" in res.output and "1.000" in res.output
    res = invoke("evaluate-changes", changes, "--truth", tmp_path, "--years", 2012, 2013)
    assert res.exit_code == 1 and "truth/signs.parquet" in res.output


def test_evaluate_names_the_command_that_scores_a_changes_table(tables, tmp_path):
    old, new = tables
    changes = tmp_path / "changes.parquet"
    assert invoke("changes", old, new, "-o", changes).exit_code == 0
    res = invoke("evaluate", changes, "--truth", tmp_path / "no-world")
    assert res.exit_code == 1
    assert res.output.strip() == (
        f"error: {changes}: is a 'changes' table; score it with signhunter evaluate-changes"
    )
    # any other problem keeps its own message
    res = invoke("evaluate", tmp_path / "nothing.parquet", "--truth", tmp_path)
    assert res.exit_code == 1 and "no such file" in res.output


def test_export_a_changes_table(tables, tmp_path):
    old, new = tables
    changes = tmp_path / "changes.parquet"
    assert invoke("changes", old, new, "-o", changes).exit_code == 0
    res = invoke("export", changes, "-o", tmp_path / "changes.geojson")
    assert res.exit_code == 0, res.output
    assert "export: 5 changes" in res.output
    fc = json.loads((tmp_path / "changes.geojson").read_text())
    props = {f["properties"]["change"]: f for f in fc["features"]}
    assert set(props) == {"unchanged", "moved", "replaced", "added", "removed"}
    removed = props["removed"]
    assert removed["geometry"]["coordinates"] == [
        removed["properties"]["old_lon"],
        removed["properties"]["old_lat"],
    ]
    assert props["moved"]["properties"]["distance_m"] == pytest.approx(20.0, abs=1e-6)
    assert props["added"]["properties"]["old_sign_id"] is None
    res = invoke("export", changes, "-o", tmp_path / "changes.gpkg")
    assert res.exit_code == 0, res.output
    pyogrio = pytest.importorskip("pyogrio")
    _, _, _, fields = pyogrio.raw.read(tmp_path / "changes.gpkg", columns=["change"])
    assert sorted(fields[0]) == ["added", "moved", "removed", "replaced", "unchanged"]


def test_run_refuses_a_year_without_frames(tmp_path):
    root = tmp_path / "survey"
    for year in ("2012", "2013"):
        (root / year).mkdir(parents=True)
    res = invoke("run", root, "-o", tmp_path / "run")
    assert res.exit_code == 1
    assert "the 2012 survey holds no segment" in res.output
    assert len(res.output.strip().splitlines()) == 1
