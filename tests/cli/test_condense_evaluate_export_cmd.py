"""condense, evaluate and export, in-process through the Typer app, chained like a shell pipe."""

from __future__ import annotations

import io
import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from signhunter.cli.app import build_app
from signhunter.geo import HAVERSINE_R, local_en_inverse, offset_to_position, position_to_offset
from signhunter.tables import read_table, write_table

LAT0, LON0 = 44.1679, -73.2520
TRUTH = [("A", "R1-1", 6.0, 40.0), ("B", "W1-1", -5.0, 120.0)]  # id, label, east, north


def at(east, north):
    return (
        float(LAT0 + np.degrees(north / HAVERSINE_R)),
        float(LON0 + np.degrees(east / (HAVERSINE_R * np.cos(np.radians(LAT0))))),
    )


def tracks_frame() -> pd.DataFrame:
    """Two tracks in segment 'seg': sign A seen from 3 cameras, sign B from 2 (exact offsets)."""
    rows, det = [], 0
    for track_id, (_, label, east, north) in enumerate(TRUTH, start=1):
        s_lat, s_lon = at(east, north)
        for k in range(3 if track_id == 1 else 2):
            c_lat, c_lon = local_en_inverse(LAT0, LON0, 0.0, 8.0 * k + 60.0 * (track_id - 1))
            fwd, left = position_to_offset(c_lat, c_lon, 0.0, s_lat, s_lon)
            lat, lon = offset_to_position(c_lat, c_lon, 0.0, fwd, left)
            rows.append(
                {
                    "detection_id": det,
                    "segment": "seg",
                    "image": f"JPEGImages/{det:03d}.jpg",
                    "frame": k + 10 * track_id,
                    "camera_lat": float(c_lat),
                    "camera_lon": float(c_lon),
                    "camera_heading": 0.0,
                    "x1": 1.0,
                    "y1": 1.0,
                    "x2": 9.0,
                    "y2": 9.0,
                    "label": label,
                    "score": 0.8,
                    "forward_m": float(fwd),
                    "left_m": float(left),
                    "lat": float(lat),
                    "lon": float(lon),
                    "track_id": track_id,
                }
            )
            det += 1
    return pd.DataFrame(rows)


def annotations_frame(segment: str = "seg") -> pd.DataFrame:
    rows = []
    for k, (sign_id, label, east, north) in enumerate(TRUTH):
        lat, lon = at(east, north)
        rows.append(
            {
                "segment": segment,
                "image": f"JPEGImages/{k:03d}.jpg",
                "frame": k,
                "camera_lat": LAT0,
                "camera_lon": LON0,
                "camera_heading": 0.0,
                "width": 64,
                "height": 48,
                "sign_id": sign_id,
                "label": label,
                "x1": 1.0,
                "y1": 1.0,
                "x2": 9.0,
                "y2": 9.0,
                "lat": lat,
                "lon": lon,
                "side": "right",
                "assembly": False,
            }
        )
    return pd.DataFrame(rows)


def parquet_bytes(df: pd.DataFrame, kind: str, tmp_path) -> bytes:
    path = tmp_path / f"{kind}.tmp.parquet"
    write_table(df, path, kind)
    return path.read_bytes()


@pytest.fixture
def runner():
    return CliRunner()


@pytest.fixture
def app():
    return build_app()


@pytest.mark.parametrize("method", ["foi", "weighted", "triangulation", "mrf"])
def test_condense_file_to_file(runner, app, tmp_path, method):
    write_table(tracks_frame(), tmp_path / "tracks.parquet", "tracks")
    out = tmp_path / "signs.parquet"
    r = runner.invoke(
        app, ["condense", str(tmp_path / "tracks.parquet"), "-o", str(out), "--method", method]
    )
    assert r.exit_code == 0, r.output
    signs = read_table(out, "signs")
    assert list(signs.sign_id) == [1, 2] and set(signs.method) == {method}
    assert f"5 detections in 2 tracks -> 2 signs (method {method}" in r.stderr
    assert signs.attrs["signhunter"]["condense"]["method"] == method


def test_condense_says_which_confidence_cues_it_could_not_read(runner, app, tmp_path):
    # no crop classifier scores: the shipped model's two classifier cues are not read for
    # either sign; with them, every cue is
    write_table(tracks_frame(), tmp_path / "tracks.parquet", "tracks")
    out = tmp_path / "signs.parquet"
    r = runner.invoke(app, ["condense", str(tmp_path / "tracks.parquet"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    note = "confidence cues not read, counted as their mean: "
    assert note + "mean_class_score for 2 of 2, mean_sign_score for 2 of 2" in r.stderr
    scored = tracks_frame().assign(class_score=0.9, sign_score=0.95)
    write_table(scored, tmp_path / "scored.parquet", "tracks")
    r = runner.invoke(app, ["condense", str(tmp_path / "scored.parquet"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "cues not read" not in r.stderr


def test_condense_stitch_options_reach_the_stage(runner, app, tmp_path):
    write_table(tracks_frame(), tmp_path / "tracks.parquet", "tracks")
    out = tmp_path / "signs.parquet"
    args = ["condense", str(tmp_path / "tracks.parquet"), "-o", str(out)]
    r = runner.invoke(app, [*args, "--stitch-same-label", "--stitch-overlap", "0.3"])
    assert r.exit_code == 0, r.output
    used = read_table(out, "signs").attrs["signhunter"]["condense"]
    assert (used["stitch_series"], used["stitch_overlap_iou"]) == (False, 0.3)
    r = runner.invoke(app, args)
    used = read_table(out, "signs").attrs["signhunter"]["condense"]
    assert (used["stitch_series"], used["stitch_overlap_iou"]) == (True, 0.5)
    r = runner.invoke(app, [*args, "--stitch-overlap", "2"])
    assert r.exit_code != 0 and "stitch_overlap_iou must be in [0, 1]" in r.output


def test_shell_pipeline_condense_then_evaluate_through_stdio(runner, app, tmp_path):
    # signhunter condense < tracks | signhunter evaluate --truth annotations.parquet
    tracks = parquet_bytes(tracks_frame(), "tracks", tmp_path)
    r = runner.invoke(app, ["condense", "--method", "triangulation"], input=tracks)
    assert r.exit_code == 0, r.stderr
    assert pq.read_table(io.BytesIO(r.stdout_bytes)).num_rows == 2
    write_table(annotations_frame(), tmp_path / "ann.parquet", "annotations")
    r2 = runner.invoke(
        app,
        [
            "evaluate",
            "-",
            "--truth",
            str(tmp_path / "ann.parquet"),
            "--radius",
            "15",
            "-o",
            str(tmp_path / "eval"),
        ],
        input=r.stdout_bytes,
    )
    assert r2.exit_code == 0, r2.stderr
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert (metrics["tp"], metrics["fp"], metrics["fn"]) == (2, 0, 0)
    assert metrics["error_p90_m"] < 0.01  # exact rays: triangulation lands on the signs
    matches = read_table(tmp_path / "eval" / "matches.parquet", "matches")
    assert sorted(matches.truth_sign_id) == ["A", "B"]
    assert "evaluation within 15 m" in r2.stderr and "R1-1" in r2.stderr
    # without -o and with stdout piped, metrics.json goes to stdout
    r3 = runner.invoke(
        app, ["evaluate", "--truth", str(tmp_path / "ann.parquet")], input=r.stdout_bytes
    )
    assert r3.exit_code == 0 and json.loads(r3.stdout)["tp"] == 2


def test_evaluate_against_an_arts_segment_folder(runner, app, tmp_path):
    from PIL import Image

    from signhunter.io.arts_xml import annotation_xml

    seg = tmp_path / "survey" / "seg"
    (seg / "Annotations").mkdir(parents=True)
    (seg / "JPEGImages").mkdir()
    for k, (sign_id, label, east, north) in enumerate(TRUTH):
        lat, lon = at(east, north)
        Image.new("RGB", (64, 48)).save(seg / "JPEGImages" / f"{k:03d}.jpg")
        xml = annotation_xml(
            f"{k:03d}.jpg",
            64,
            48,
            LAT0,
            LON0,
            0.0,
            [
                {
                    "sign_id": sign_id,
                    "label": label,
                    "x1": 1,
                    "y1": 1,
                    "x2": 9,
                    "y2": 9,
                    "lat": lat,
                    "lon": lon,
                }
            ],
        )
        (seg / "Annotations" / f"{k:03d}.xml").write_bytes(xml)
    signs = tmp_path / "signs.parquet"
    runner.invoke(
        app,
        ["condense", *[], "-o", str(signs)],
        input=parquet_bytes(tracks_frame(), "tracks", tmp_path),
    )
    r = runner.invoke(
        app,
        ["evaluate", str(signs), "--truth", str(seg), "-o", str(tmp_path / "ev"), "--match-class"],
    )
    assert r.exit_code == 0, r.stderr
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text())
    assert (m["tp"], m["fn"], m["match_class"]) == (2, 0, True)
    assert list(m["per_segment"]) == ["seg"]


def _condense_and_evaluate(runner, app, tmp_path, truth):
    """The tracks fixture condensed, then evaluated against the annotations ``truth``."""
    write_table(tracks_frame(), tmp_path / "t.parquet", "tracks")
    runner.invoke(app, ["condense", str(tmp_path / "t.parquet"), "-o", str(tmp_path / "s.parquet")])
    write_table(truth, tmp_path / "ann.parquet", "annotations")
    signs, ann, out = (str(tmp_path / n) for n in ("s.parquet", "ann.parquet", "ev"))
    return runner.invoke(app, ["evaluate", signs, "--truth", ann, "-o", out])


def test_evaluate_warns_about_segments_missing_in_truth(runner, app, tmp_path):
    r = _condense_and_evaluate(runner, app, tmp_path, annotations_frame("other"))
    assert r.exit_code == 0, r.stderr
    assert "1 segment(s) of the signs are not in the truth (seg)" in r.stderr
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text())
    assert (m["tp"], m["fp"], m["fn"]) == (0, 2, 2)


def test_evaluate_with_empty_truth_is_a_clear_zero(runner, app, tmp_path):
    r = _condense_and_evaluate(runner, app, tmp_path, annotations_frame().iloc[:0])
    assert r.exit_code == 0, r.stderr
    assert "the truth holds no signs" in r.stderr
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text())
    assert m["tp"] == 0 and m["recall"] is None and m["precision"] == 0.0


@pytest.mark.parametrize("radius", ["0", "-3", "nan"])
def test_bad_radius_is_one_line(runner, app, tmp_path, radius):
    r = runner.invoke(app, ["evaluate", "x.parquet", "--truth", str(tmp_path), "--radius", radius])
    assert r.exit_code == 2
    assert "radius must be a positive number" in r.stderr
    assert "Traceback" not in r.output and len(r.stderr.strip().splitlines()) == 1


def test_condense_errors_are_one_line(runner, app, tmp_path):
    r = runner.invoke(app, ["condense", str(tmp_path / "none.parquet"), "-o", "x.parquet"])
    assert r.exit_code == 1 and "none.parquet: no such file" in r.stderr
    r = runner.invoke(app, ["condense", "-o", "x.parquet", "--method", "kalman"], input=b"")
    assert r.exit_code == 2 and "expected one of foi, mrf, triangulation, weighted" in r.stderr
    write_table(annotations_frame(), tmp_path / "ann.parquet", "annotations")
    r = runner.invoke(app, ["condense", str(tmp_path / "ann.parquet"), "-o", "x.parquet"])
    assert r.exit_code == 1 and "missing column" in r.stderr and "Traceback" not in r.output


@pytest.mark.parametrize("suffix", [".geojson", ".csv", ".gpkg", ".kml"])
def test_export_formats_open_in_gdal(runner, app, tmp_path, suffix):
    pyogrio = pytest.importorskip("pyogrio", reason="pyogrio (GDAL) is not installed")
    write_table(tracks_frame(), tmp_path / "t.parquet", "tracks")
    runner.invoke(app, ["condense", str(tmp_path / "t.parquet"), "-o", str(tmp_path / "s.parquet")])
    out = tmp_path / f"signs{suffix}"
    r = runner.invoke(app, ["export", str(tmp_path / "s.parquet"), "-o", str(out)])
    assert r.exit_code == 0, r.stderr
    signs = read_table(tmp_path / "s.parquet", "signs")
    kwargs = {"X_POSSIBLE_NAMES": "lon", "Y_POSSIBLE_NAMES": "lat"} if suffix == ".csv" else {}
    _, _, geometry, _ = pyogrio.raw.read(out, **kwargs)
    info = pyogrio.read_info(out, **kwargs)
    assert info["features"] == 2
    assert info["crs"] == (None if suffix == ".csv" else "EPSG:4326")  # CSV carries no CRS
    import struct

    xy = np.array([struct.unpack("<dd", bytes(g)[5:21]) for g in geometry])
    tol = 1e-9 if suffix != ".kml" else 1e-7  # GDAL's KML writer prints 15 significant digits
    assert xy[:, 0] == pytest.approx(signs.lon.to_numpy(), abs=tol)
    assert xy[:, 1] == pytest.approx(signs.lat.to_numpy(), abs=tol)


def test_export_unknown_suffix(runner, app, tmp_path):
    r = runner.invoke(app, ["export", "s.parquet", "-o", str(tmp_path / "x.shp")])
    assert r.exit_code == 2
    assert "unknown export format '.shp': expected one of .csv, .geojson, .gpkg, .kml" in r.stderr
