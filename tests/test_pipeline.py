"""The whole run: ``signhunter run`` and the shell pipeline of the single commands agree.

Uses the shipped detector and similarity network on a tiny synthetic world (full 1920x1080
frames: the shipped detector works at native scale), so it is the README's pipeline as a user
types it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from cli_helpers import synth_world
from typer.testing import CliRunner

from signhunter import tables
from signhunter.cli.app import build_app
from signhunter.evaluate.metrics import METRE_KEYS

pytestmark = pytest.mark.slow  # the whole pipeline on full-size frames


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipeline") / "world"
    synth_world(out, "--segments", 1, "--frames", 4, "--seed", 11, "--environment", "town")
    return out


@pytest.fixture(scope="module")
def run_dir(world):
    out = world.parent / "run"
    r = CliRunner().invoke(
        build_app(), ["run", str(world), "-o", str(out), "--workers", "0", "--threads", "1"]
    )
    assert r.exit_code == 0, r.output
    assert "signs" in r.output and "report:" in r.output
    return out


def test_run_writes_every_file(run_dir):
    for name in (
        "cameras.parquet",
        "detections.parquet",
        "tracks.parquet",
        "signs.parquet",
        "metrics.json",
        "matches.parquet",
        "report.html",
    ):
        assert (run_dir / name).is_file(), name
    dets = tables.read_table(run_dir / "detections.parquet", "detections")
    tracks = tables.read_table(run_dir / "tracks.parquet", "tracks")
    signs = tables.read_table(run_dir / "signs.parquet", "signs")
    assert len(tracks) == len(dets)
    # each sign condenses one (stitched) track: never more signs than tracks, never a
    # detection counted twice, every sign seen in the frames its track spans
    tracked = tracks[tracks["track_id"] >= 0]
    assert len(signs) <= tracked["track_id"].nunique()
    assert (signs["n_detections"] >= 1).all()
    assert signs["n_detections"].sum() <= len(tracked)
    assert (signs["first_frame"] <= signs["last_frame"]).all()
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["tp"] + metrics["fn"] == metrics["n_truth"] > 0
    assert metrics["tp"] + metrics["fp"] == len(signs)
    assert not list(run_dir.glob(".*.parts"))  # the resume folder is gone after a full run
    # the camera path: every frame of the 1 x 4 world, whatever was detected in it
    cameras = tables.read_table(run_dir / "cameras.parquet", "frames")
    assert cameras["frame"].tolist() == [0, 1, 2, 3]
    assert set(dets["frame"]) <= set(cameras["frame"])


def test_run_keeps_every_box_down_to_the_sightings_threshold(run_dir):
    """sightings.parquet holds the boxes down to 0.1 from the same detection pass; those at
    the cut are detections.parquet itself, row for row (renumbered in the same order). That
    these are the boxes of a pass at the cut is test_the_four_commands_write_the_tables_run_
    writes (detect at 0.5 against run's detections, byte for byte)."""
    from signhunter.detect.stage import sign_here_score

    dets = tables.read_table(run_dir / "detections.parquet", "detections")
    seen = tables.read_table(run_dir / "sightings.parquet", "detections")
    here = sign_here_score(seen)
    assert (here >= 0.1).all() and (here < 0.5).any()  # it holds boxes under the cut
    at_cut = seen[here >= 0.5].reset_index(drop=True).drop(columns="detection_id")
    assert at_cut.equals(dets.drop(columns="detection_id"))
    assert dets["detection_id"].tolist() == list(range(len(dets)))
    assert dets.attrs["signhunter"]["score_threshold"] == 0.5
    meta = seen.attrs["signhunter"]
    assert meta["score_threshold"] == 0.1 and meta["role"] == "sightings"


def test_shell_pipeline_gives_the_same_metrics(world, run_dir):
    exe = f'"{sys.executable}" -m signhunter'
    cmd = (
        f"{exe} detect '{world}' --workers 0 --threads 1 | {exe} track | {exe} condense | "
        f"{exe} evaluate --truth '{world}' --radius 15"
    )
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run(
        ["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True, env=env, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    piped = json.loads(proc.stdout)
    ran = json.loads((run_dir / "metrics.json").read_text())
    for key in ("tp", "fp", "fn", "precision", "recall", "f1", *METRE_KEYS):
        assert piped[key] == ran[key], key
    assert "Traceback" not in proc.stderr


def test_the_four_commands_write_the_tables_run_writes(world, run_dir, tmp_path):
    """Stage by stage into files, the commands give the tables of ``run``: the same rows and
    columns, and the same metadata but for the names of the input files (``source``)."""
    import pyarrow.parquet as pq

    out = tmp_path / "cmds"
    out.mkdir()
    app = build_app()
    steps = [
        ["detect", str(world), "-o", str(out / "detections.parquet"), "--workers", "0",
         "--threads", "1"],
        ["track", str(out / "detections.parquet"), "-o", str(out / "tracks.parquet")],
        ["condense", str(out / "tracks.parquet"), "-o", str(out / "signs.parquet")],
        ["evaluate", str(out / "signs.parquet"), "--truth", str(world), "--radius", "15",
         "-o", str(out)],
    ]  # fmt: skip
    for argv in steps:
        r = CliRunner().invoke(app, argv)
        assert r.exit_code == 0, (argv[0], r.output)
    for name in ("detections", "tracks", "signs", "matches"):
        a, b = pq.read_table(run_dir / f"{name}.parquet"), pq.read_table(out / f"{name}.parquet")
        assert a.schema.remove_metadata() == b.schema.remove_metadata(), name
        assert a.equals(b), name
        meta_a, meta_b = (json.loads(t.schema.metadata[b"signhunter"]) for t in (a, b))
        meta_a.pop("source", None), meta_b.pop("source", None)
        assert meta_a == meta_b, name


def test_run_on_a_missing_path_is_one_line(tmp_path):
    r = CliRunner().invoke(build_app(), ["run", str(tmp_path / "none"), "-o", str(tmp_path / "r")])
    assert r.exit_code != 0
    assert "Traceback" not in r.output and "none" in r.output


def test_run_with_an_unknown_method_fails_before_detecting(world, tmp_path):
    r = CliRunner().invoke(
        build_app(), ["run", str(world), "-o", str(tmp_path / "r"), "--method", "median"]
    )
    assert r.exit_code != 0 and "expected one of" in r.output
    assert not (tmp_path / "r" / "detections.parquet").exists()


def test_run_with_an_unknown_sign_filter_fails_before_detecting(world, tmp_path):
    r = CliRunner().invoke(
        build_app(), ["run", str(world), "-o", str(tmp_path / "r"), "--sign-filter", "best"]
    )
    assert r.exit_code != 0 and "unknown sign filter 'best': expected one of" in r.output
    assert not (tmp_path / "r" / "detections.parquet").exists()


def test_run_passes_the_high_score_on_to_track(world, tmp_path):
    out = tmp_path / "low"
    args = ["run", str(world), "-o", str(out), "--workers", "0", "--threads", "1"]
    r = CliRunner().invoke(build_app(), [*args, "--high-score", "1.5"])
    assert r.exit_code != 0 and "high_score must be in [0, 1]" in r.output
    assert not (out / "detections.parquet").exists()
    r = CliRunner().invoke(build_app(), [*args, "--score-threshold", "0.3", "--high-score", "0.5"])
    assert r.exit_code == 0, r.output
    t = tables.read_table(out / "tracks.parquet", "tracks")
    assert t.attrs["signhunter"]["track"]["high_score"] == 0.5
    here = t["det_score"] * t["sign_score"]
    assert t["low"].any() and (t["low"] == (here < 0.5)).all()  # those under the high score
    signs = tables.read_table(out / "signs.parquet", "signs")
    assert signs["n_detections"].sum() <= int((~t["low"]).sum())  # placed by the high ones


def test_run_on_data_without_truth_removes_an_earlier_runs_scores(world, tmp_path):
    """A second run into a folder, on data without annotations, left the first run's
    metrics.json, matches.parquet and report.html beside its new signs."""
    import re
    import shutil

    bare = tmp_path / "bare"
    shutil.copytree(world, bare, ignore=shutil.ignore_patterns("truth"))
    for xml in bare.rglob("*.xml"):  # the same frames and poses, no annotated sign
        xml.write_text(re.sub(r"<object>.*?</object>", "", xml.read_text(), flags=re.S))
    out = tmp_path / "run"
    out.mkdir()
    for name in ("metrics.json", "matches.parquet", "report.html"):
        (out / name).write_text("from an earlier run")
    r = CliRunner().invoke(
        build_app(), ["run", str(bare), "-o", str(out), "--workers", "0", "--threads", "1"]
    )
    assert r.exit_code == 0, r.output
    assert (out / "signs.parquet").is_file()
    for name in ("metrics.json", "matches.parquet", "report.html"):
        assert not (out / name).exists(), name
    assert "removed an earlier run's metrics.json, matches.parquet, report.html" in r.output


def test_run_without_sightings_writes_none_and_removes_an_earlier_runs(world, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "sightings.parquet").write_text("from an earlier run")
    args = ["run", str(world), "-o", str(out), "--workers", "0", "--threads", "1"]
    r = CliRunner().invoke(build_app(), [*args, "--sightings-threshold", "0"])
    assert r.exit_code == 0, r.output
    assert not (out / "sightings.parquet").exists()
    assert "removed an earlier run's sightings.parquet (not this run's: no sightings" in r.output
    # a threshold that is no score is refused before any work
    r = CliRunner().invoke(build_app(), [*args, "--sightings-threshold", "1.5"])
    assert r.exit_code != 0
    assert "sightings threshold 1.5: expected a number in (0, 1]" in r.output
