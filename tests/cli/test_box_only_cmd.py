"""Box-only photographs from the CLI: mixed training, detect --boxes-only, evaluate-detector."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import detect_world as world_mod
import pytest
from cli_helpers import detect, train_detector, trained_detector
from typer.testing import CliRunner

from signhunter.cli.app import build_app

runner = CliRunner()
# the box-only tests' detector: class-agnostic, the box-only set cut in blocks of 2 frames
BOX_ONLY = ["--classes", "agnostic", "--eval-frames", "2", "--block-frames", "2"]


def _gtsdb_copy(segment: Path, dest: Path) -> Path:
    """The segment's frames as a GTSDB folder: images/ and gt.txt (inclusive right/bottom)."""
    from signhunter.io.segments import read_survey

    s = read_survey([segment])
    (dest / "images").mkdir(parents=True)
    for image in s.frames["image"]:
        shutil.copy(segment / image, dest / "images" / Path(image).name)
    lines = [
        f"{Path(r.image).stem}.ppm;{round(r.x1)};{round(r.y1)};{round(r.x2) - 1};"
        f"{round(r.y2) - 1};1"
        for r in s.annotations.itertuples()
    ]
    (dest / "gt.txt").write_text("\n".join(lines) + "\n")
    return dest


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("box_world")
    world_mod.write_world(root, n_segments=2, n_frames=4)
    real = _gtsdb_copy(root / "seg1", root.parent / (root.name + "_gtsdb") / "photos")
    model, _ = trained_detector(root, "--steps", "1", *BOX_ONLY)
    return root, real, model


def _train(out, *extra):
    return train_detector(out, *extra, "--steps", "2", *BOX_ONLY)


@pytest.mark.slow
def test_train_detector_mixes_synthetic_and_box_only_sources(data, tmp_path):
    root, real, model = data
    res = _train(
        tmp_path / "m", str(root), str(real), "--weight", "1", "--weight", "3", "--init", str(model)
    )
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "m" / "metrics.json").read_text())
    prov = doc["provenance"]
    assert "--weight 1.0 --weight 3.0" in prov["command"]
    assert prov["train_config"]["init"] == str(model)
    # the box-only set was cut in blocks of 2 and split on its own
    assert any(s.startswith("photos#") for s in prov["test_segments"])
    assert set(doc["test"]["sources"]) == {str(root), str(real)}
    assert doc["test"]["sources"][str(real)]["gps_error"]["n"] == 0  # no positions to miss


def test_a_weight_per_path_is_required(data, tmp_path):
    root, real, _ = data
    res = _train(tmp_path / "m", str(root), str(real), "--weight", "1")
    assert res.exit_code == 2
    assert "--weight given 1 times for 2 paths" in res.output and "Traceback" not in res.output


def test_detect_needs_boxes_only_for_photographs_without_gps(data, tmp_path):
    _, real, model = data
    res = runner.invoke(
        build_app(), ["detect", str(real), "-o", str(tmp_path / "d.parquet"), "--model", str(model)]
    )
    assert res.exit_code == 1 and "give --boxes-only" in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_run_refuses_photographs_without_gps_before_any_work(data, tmp_path):
    _, real, model = data
    out = tmp_path / "run"
    res = runner.invoke(build_app(), ["run", str(real), "-o", str(out), "--model", str(model)])
    assert res.exit_code == 1 and "no camera positions" in res.output
    assert "detect --boxes-only" in res.output and len(res.output.strip().splitlines()) == 1
    assert not (out / "detections.parquet").exists()


def _needs_classifier(model):
    from signhunter.detect.classifier import has_classifier

    return not has_classifier(model)


@pytest.mark.slow
def test_detect_boxes_only_then_evaluate_detector_and_unboxed(data, tmp_path):
    from signhunter.tables import read_table

    root, real, model = data
    if _needs_classifier(model):  # an agnostic detector needs a classifier beside it
        res = runner.invoke(
            build_app(),
            [
                "train",
                "classifier",
                str(root),
                "--out",
                str(model),
                "--epochs",
                "1",
                "--threads",
                "1",
                "--renders-per-class",
                "0",
                "--no-background",
            ],
        )
        assert res.exit_code == 0, res.output
    out = tmp_path / "d.parquet"
    res = detect(real, out, model, "--boxes-only", "--score-threshold", 0)
    assert res.exit_code == 0, res.output
    assert "boxes only: no offsets, no positions" in res.output
    df = read_table(out, "detections")
    assert len(df) and df[["lat", "lon", "forward_m", "left_m"]].isna().all().all()
    assert df.attrs["signhunter"]["boxes_only"] is True

    metrics = tmp_path / "m.json"
    res = runner.invoke(
        build_app(), ["evaluate-detector", str(out), str(real), "-o", str(metrics), "--cut", "0.5"]
    )
    assert res.exit_code == 0, res.output
    assert "class-agnostic AP@0.5" in res.output and "by size" in res.output
    m = json.loads(metrics.read_text())["agnostic"]
    assert set(m["by_size"]) == {"small", "medium", "large"} and m["cut"] == 0.5
    assert 0.0 <= m["ap50"] <= 1.0

    res = _train(
        tmp_path / "u", str(root), str(real), "--unboxed", str(out), "--unboxed-score", "0"
    )
    assert res.exit_code == 0, res.output
    assert "unboxed signs ignored by the loss" in res.output


def test_two_sources_with_the_same_segment_names_stay_apart(tmp_path):
    from signhunter.cli.common import read_sources

    for world in ("a", "b"):
        world_mod.write_world(tmp_path / world, n_segments=1, n_frames=2, seed=ord(world))
    survey, sources = read_sources([tmp_path / "a", tmp_path / "b"], [1, 2])
    names = [s for _, segs, _ in sources for s in segs]
    assert len(set(names)) == 2, names  # both hold seg0: the names are made unique
    for (_, segs, _), world in zip(sources, ("a", "b"), strict=True):
        assert survey.roots[segs[0]] == tmp_path / world / "seg0"
    assert survey.frames.groupby("segment").size().tolist() == [2, 2]
