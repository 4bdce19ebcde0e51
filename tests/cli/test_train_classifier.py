from __future__ import annotations

import json

import detect_world as world_mod
import pytest
from cli_helpers import trained_detector
from typer.testing import CliRunner

from signhunter.cli.app import build_app

runner = CliRunner()


@pytest.fixture(scope="module")
def world_and_detector(tmp_path_factory):
    root = tmp_path_factory.mktemp("clf_cli_world")
    world_mod.write_world(root, n_segments=3, n_frames=4)
    model, _ = trained_detector(root, "--steps", "2", "--eval-frames", "2", "--classes", "agnostic")
    return root, model


def test_an_agnostic_detector_without_classifier_is_refused_by_detect(world_and_detector, tmp_path):
    root, model = world_and_detector
    if (model / "classifier.json").exists():
        pytest.skip("the classifier was trained first")
    result = runner.invoke(build_app(), ["detect", str(root), "-o", str(tmp_path / "d.parquet"),
                                         "--model", str(model), "--workers", "0"])  # fmt: skip
    assert result.exit_code != 0
    assert "train it with signhunter train classifier" in result.output
    assert "Traceback" not in result.output


@pytest.mark.slow
def test_train_classifier_then_detect_two_stage(world_and_detector, tmp_path):
    from signhunter.tables import read_table

    root, model = world_and_detector
    result = runner.invoke(
        build_app(),
        ["train", "classifier", str(root), "--out", str(model), "--epochs", "3",
         "--crop-px", "16", "--batch-size", "16", "--renders-per-class", "2"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "top-1 accuracy" in result.output and "trained 3 epochs" in result.output
    doc = json.loads((model / "classifier.json").read_text())
    detector = json.loads((model / "config.json").read_text())
    # the detector's split, taken from its config.json
    assert doc["provenance"]["test_segments"] == detector["provenance"]["test_segments"]
    assert doc["provenance"]["command"].startswith(f"signhunter train classifier {root}")
    assert "--crop-px 16" in doc["provenance"]["command"]
    signs = [c for c in doc["config"]["classes"] if c != "not-a-sign"]  # and the background
    assert doc["provenance"]["metrics"]["n_rendered_crops"] == 2 * len(signs)
    out = tmp_path / "d.parquet"
    result = runner.invoke(
        build_app(),
        ["detect", str(root), "-o", str(out), "--model", str(model), "--workers", "0",
         "--score-threshold", "0"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    df = read_table(out, "detections")
    assert len(df) and set(df["label"]) <= set(doc["config"]["classes"])
    assert {"det_score", "class_score"} <= set(df.columns)


def test_a_classifier_is_refused_beside_a_detector_with_its_own_classes(tmp_path):
    from signhunter.detect.builders import build_model
    from signhunter.detect.weights import save_model

    save_model(build_model(world_mod.tiny_config()), tmp_path / "m")
    world_mod.write_world(tmp_path / "w", n_segments=1, n_frames=2)
    result = runner.invoke(
        build_app(), ["train", "classifier", str(tmp_path / "w"), "--out", str(tmp_path / "m")]
    )
    assert result.exit_code == 2 and "class-agnostic" in result.output
    assert "Traceback" not in result.output


def test_negatives_of_one_path_match_the_longer_names_of_a_mixed_run(tmp_path):
    """``detect data/train/seg_000`` names its segment ``seg_000``; a trainer over two paths
    that both hold ``seg_000`` calls it ``train/seg_000``: the table is matched by folder (its
    mined false positives were silently none)."""
    from types import SimpleNamespace

    import pandas as pd

    from signhunter.cli.common import read_detections_for
    from signhunter.tables import write_table

    folder = tmp_path / "train" / "seg_000"
    folder.mkdir(parents=True)
    row = dict(
        segment="seg_000", image="JPEGImages/000000.jpg", frame=0, camera_lat=44.0,
        camera_lon=-73.0, camera_heading=0.0, detection_id=0, label="R1-1", score=0.9,
        x1=1.0, y1=1.0, x2=9.0, y2=9.0, forward_m=10.0, left_m=1.0, lat=44.0001, lon=-73.0,
    )  # fmt: skip
    df = pd.DataFrame([row, dict(row, segment="elsewhere", detection_id=1)])
    path = tmp_path / "mine.parquet"
    meta = {"segments": {"seg_000": str(folder), "elsewhere": str(tmp_path / "x")}}
    write_table(df, path, "detections", metadata=meta)
    survey = SimpleNamespace(roots={"train/seg_000": folder, "backdrop/seg_000": tmp_path / "b"})
    got = read_detections_for([path], survey)
    assert list(got["segment"]) == ["train/seg_000", "elsewhere"]
