"""``signhunter train confidence`` and condense's sign filters, in-process through the Typer app."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from signhunter.cli.app import build_app
from signhunter.condense.confidence import FEATURES, load_confidence
from signhunter.tables import read_table, write_table
from tests.cli.test_condense_evaluate_export_cmd import annotations_frame, tracks_frame


def _tables(tmp_path, segments=("a", "b")):
    """One tracks table per segment ('a' and 'b'): each holds signs A and B (true) and a far
    look-alike seen once (false); the annotations of each segment."""
    tables, truth = [], []
    for seg in segments:
        t = tracks_frame().assign(segment=seg)
        ghost = t.iloc[[0]].assign(
            track_id=9, detection_id=99, frame=40, score=0.3, lat=t["lat"].iloc[0] + 0.01
        )
        path = tmp_path / f"tracks-{seg}.parquet"
        write_table(pd.concat([t, ghost], ignore_index=True), path, "tracks")
        tables.append(path)
        truth.append(tmp_path / f"ann-{seg}.parquet")
        write_table(annotations_frame(seg), truth[-1], "annotations")
    return tables, truth


@pytest.fixture
def runner():
    return CliRunner()


def test_train_confidence_writes_a_model_condense_reads(runner, tmp_path):
    app = build_app()
    tables, truth = _tables(tmp_path)
    out = tmp_path / "conf.json"
    args = ["train", "confidence", *map(str, tables), "--out", str(out)]
    r = runner.invoke(app, [*args, "--truth", str(truth[0]), "--truth", str(truth[1])])
    assert r.exit_code == 0, r.output
    assert "confidence model from 6 signs (4 true, 4 truth signs)" in r.stderr
    model = load_confidence(out)
    doc = json.loads(out.read_text())
    assert doc["provenance"]["true_signs"] == 4 and doc["provenance"]["signs"] == 6
    assert "signhunter train confidence" in model.provenance["command"]
    # condense with that model: the ghost (one weak sighting, far from the rest) goes
    signs_path = tmp_path / "signs.parquet"
    r = runner.invoke(
        app,
        [
            "condense",
            str(tables[0]),
            "-o",
            str(signs_path),
            "--sign-filter",
            "confidence",
            "--confidence-model",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    signs = read_table(signs_path, "signs")
    assert sorted(signs["sign_id"]) == [1, 2]
    assert "1 of 3 dropped by the confidence filter" in r.stderr
    assert signs["confidence"].between(0, 1).all()
    # the paper's: every track a sign, each with its confidence
    r = runner.invoke(
        app, ["condense", str(tables[0]), "-o", str(signs_path), "--sign-filter", "none"]
    )
    assert r.exit_code == 0, r.output
    assert len(read_table(signs_path, "signs")) == 3


def test_train_confidence_weighs_the_cues_it_is_given(runner, tmp_path):
    app = build_app()
    tables, truth = _tables(tmp_path)
    out = tmp_path / "conf.json"
    truths = ["--truth", str(truth[0]), "--truth", str(truth[1])]
    args = ["train", "confidence", *map(str, tables), "--out", str(out), *truths]
    r = runner.invoke(app, [*args, "--features", "log_detections, max_score"])
    assert r.exit_code == 0, r.output
    model = load_confidence(out)
    assert model.features == ("log_detections", "max_score")
    assert "--features log_detections,max_score" in model.provenance["command"]
    r = runner.invoke(app, args)  # default: every cue
    assert r.exit_code == 0, r.output
    assert load_confidence(out).features == tuple(FEATURES)
    for bad, message in (
        ("colour", "unknown cue 'colour': expected one of log_detections"),
        ("max_score,max_score", "names a cue twice"),
        (",", "an empty cue name"),
    ):
        r = runner.invoke(app, [*args, "--features", bad])
        assert r.exit_code != 0 and message in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1


def test_train_confidence_errors_are_one_line(runner, tmp_path):
    app = build_app()
    tables, truth = _tables(tmp_path)
    ann = truth[0]
    base = ["train", "confidence", *map(str, tables), "--out", str(tmp_path / "c.json")]
    r = runner.invoke(app, [*base, "--truth", str(ann)])
    assert r.exit_code != 0 and "1 --truth folder(s) for 2 tracks table(s)" in r.stderr
    r = runner.invoke(app, base)  # no --truth and no segments in the metadata
    assert r.exit_code != 0 and "no --truth and no segments" in r.stderr
    r = runner.invoke(app, [*base, "--truth", str(ann), "--truth", str(ann), "--radius", "-1"])
    assert r.exit_code != 0 and "radius must be a positive number" in r.stderr
    for result in (r,):
        assert "Traceback" not in result.output and len(result.stderr.strip().splitlines()) == 1


def test_condense_rejects_bad_filter_and_model(runner, tmp_path):
    app = build_app()
    tables, _ = _tables(tmp_path)
    r = runner.invoke(app, ["condense", str(tables[0]), "--sign-filter", "best"])
    assert r.exit_code != 0 and "expected one of confidence, count, none" in r.stderr
    bad = tmp_path / "bad.json"
    bad.write_text("[]")
    r = runner.invoke(app, ["condense", str(tables[0]), "--confidence-model", str(bad)])
    assert r.exit_code != 0 and "not a signhunter confidence model" in r.stderr
    assert str(bad) in r.stderr


def test_train_confidence_boosted(runner, tmp_path):
    app = build_app()
    tables, truth = _tables(tmp_path, segments=("a", "b", "c", "d"))  # 12 signs, 8 true
    out = tmp_path / "boosted.json"
    args = ["train", "confidence", *map(str, tables), "--out", str(out)]
    args += [a for t in truth for a in ("--truth", str(t))]
    r = runner.invoke(app, [*args, "--model", "boosted", "--trees", "20", "--min-leaf", "2"])
    assert r.exit_code == 0, r.output
    assert "boosted confidence model from 12 signs (8 true, 8 truth signs)" in r.stderr
    doc = json.loads(out.read_text())
    assert doc["model"]["type"] == "boosted" and len(doc["model"]["trees"]) == 20
    assert doc["model"]["params"]["min_leaf"] == 2
    assert "--model boosted --l2 1.0 --trees 20 --min-leaf 2" in doc["provenance"]["command"]
    signs_path = tmp_path / "signs.parquet"
    r = runner.invoke(
        app, ["condense", str(tables[0]), "-o", str(signs_path), "--confidence-model", str(out)]
    )
    assert r.exit_code == 0, r.output
    signs = read_table(signs_path, "signs")
    assert sorted(signs["sign_id"]) == [1, 2]  # the ghost goes, as with the logistic model
    for bad, message in (
        (["--model", "forest"], "unknown 'forest': expected one of logistic, boosted"),
        (["--trees", "5"], "--trees is an option of --model boosted, not --model logistic"),
        (
            ["--model", "boosted", "--learning-rate", "2"],
            "--learning-rate (learning_rate) must be in (0, 1], got 2.0",
        ),
    ):
        r = runner.invoke(app, [*args, *bad])
        assert r.exit_code != 0 and message in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    few = tables[:3]  # 9 signs: too few
    few_args = ["train", "confidence", *map(str, few), "--out", str(out), "--model", "boosted"]
    r = runner.invoke(app, [*few_args, *[a for t in truth[:3] for a in ("--truth", str(t))]])
    assert r.exit_code != 0 and "need at least 10 signs to fit trees" in r.stderr
