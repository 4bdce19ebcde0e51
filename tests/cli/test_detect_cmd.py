from __future__ import annotations

import json

import detect_world as world_mod
import pytest
from cli_helpers import detect, trained_detector
from typer.testing import CliRunner

from signhunter.cli.app import build_app

runner = CliRunner()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli_world")
    world_mod.write_world(root, n_segments=2, n_frames=3)
    model, output = trained_detector(root, "--steps", "2", "--eval-frames", "2")
    return root, model, output


def test_train_detector_writes_weights_config_and_the_command(trained):
    root, model, output = trained
    assert "trained 2 steps" in output and "mAP@0.5" in output
    doc = json.loads((model / "config.json").read_text())
    cmd = doc["provenance"]["command"]
    assert cmd.startswith(f"signhunter train detector {root}") and "--fpn-channels 16" in cmd
    assert doc["config"]["classes"] and (model / "model.safetensors").is_file()


def test_detect_then_evaluate_detector(trained, tmp_path):
    from signhunter.tables import read_table

    root, model, _ = trained
    out = tmp_path / "d.parquet"
    result = detect(root, out, model, "--score-threshold", 0)
    assert result.exit_code == 0, result.output
    assert "6 frames" in result.output and "0 skipped images" in result.output
    df = read_table(out, "detections")
    meta = df.attrs["signhunter"]
    assert meta["segments"] == {
        "seg0": str((root / "seg0").resolve()),
        "seg1": str((root / "seg1").resolve()),
    }
    assert meta["transform"] == "spherical" and len(df) > 0
    assert not (tmp_path / ".d.parquet.parts").exists()  # the work folder goes once merged
    metrics = tmp_path / "m.json"
    result = runner.invoke(
        build_app(), ["evaluate-detector", str(out), str(root), "-o", str(metrics)]
    )
    assert result.exit_code == 0, result.output
    m = json.loads(metrics.read_text())
    assert 0.0 <= m["map50"] <= 1.0 and m["n_frames"] == 6


def test_bad_model_folder_is_one_line_not_a_traceback(trained, tmp_path):
    root, _, _ = trained
    (tmp_path / "m").mkdir()
    result = runner.invoke(
        build_app(),
        ["detect", str(root), "-o", str(tmp_path / "d.parquet"), "--model", str(tmp_path / "m")],
    )
    assert result.exit_code == 1
    assert "missing model.safetensors" in result.output and "Traceback" not in result.output


def test_pretrained_coco_without_network_is_a_named_error(trained, tmp_path, monkeypatch):
    root, _, _ = trained
    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    result = runner.invoke(
        build_app(),
        [
            "train",
            "detector",
            str(root),
            "--out",
            str(tmp_path / "o"),
            "--preset",
            "paper",
            "--pretrained",
            "coco",
            "--steps",
            "1",
        ],
    )
    assert result.exit_code == 1
    assert "cannot get torchvision's COCO weights" in result.output


def _one_segment(trained, tmp_path):
    """(survey folder holding a copy of the tiny world's seg0, model folder)."""
    import shutil

    root, model, _ = trained
    survey = tmp_path / "survey"
    shutil.copytree(root / "seg0", survey / "seg0")
    return survey, model


def test_an_empty_segment_is_named_and_skipped(trained, tmp_path):
    survey, model = _one_segment(trained, tmp_path)
    (survey / "empty" / "Annotations").mkdir(parents=True)
    (survey / "empty" / "JPEGImages").mkdir()
    out = tmp_path / "d.parquet"
    result = detect(survey, out, model)
    assert result.exit_code == 0, result.output
    assert "skipped segment" in result.output and "empty" in result.output
    assert "3 frames" in result.output and out.is_file()
    only_empty = detect(survey / "empty", out, model)
    assert only_empty.exit_code == 1 and "no usable frame" in only_empty.output


def test_a_zero_byte_image_is_named_and_counted(trained, tmp_path):
    """The reader skips the frame (corrupt-image); detect's summary counts and names it, and
    the detections table records it (it was dropped without a word)."""
    from signhunter.tables import read_table

    survey, model = _one_segment(trained, tmp_path)
    first = sorted((survey / "seg0" / "JPEGImages").iterdir())[0]
    first.write_bytes(b"")
    out = tmp_path / "d.parquet"
    result = detect(survey, out, model)
    assert result.exit_code == 0, result.output
    assert "2 frames" in result.output and "1 skipped images" in result.output
    assert f"skipped {first}: not an image" in result.output
    meta = read_table(out, "detections").attrs["signhunter"]
    assert meta["skipped_images"] == [str(first)]


def test_detect_writes_its_sightings_from_the_same_pass(trained, tmp_path):
    """--sightings: every box down to --sightings-threshold; the detections are those a pass at
    the cut gives, row for row."""
    from signhunter.detect.stage import sign_here_score
    from signhunter.tables import read_table

    root, model, _ = trained
    plain, out, seen = tmp_path / "plain.parquet", tmp_path / "d.parquet", tmp_path / "s.parquet"
    assert detect(root, plain, model, "--score-threshold", 0.02).exit_code == 0
    r = detect(root, out, model, "--score-threshold", 0.02, "--sightings", seen,
               "--sightings-threshold", 0.01)  # fmt: skip
    assert r.exit_code == 0, r.output
    dets, low = read_table(out, "detections"), read_table(seen, "detections")
    assert read_table(plain, "detections").equals(dets)
    assert len(low) > len(dets) and (sign_here_score(low) >= 0.01).all()
    assert f"{len(low)} sightings -> {seen}" in r.output
    assert low.attrs["signhunter"]["role"] == "sightings"
    for bad, why in (
        (["--sightings", "-"], "--sightings needs a file"),
        (["--sightings", tmp_path / "x.parquet"], "is the detections' own output"),
        (["--sightings-threshold", 0.2], "--sightings-threshold names no table"),
        (["--sightings", seen, "--sightings-threshold", 0], "sightings threshold 0.0"),
    ):
        r = detect(root, tmp_path / "x.parquet", model, "--score-threshold", 0.02, *bad)
        assert r.exit_code != 0 and why in r.output, r.output


def test_a_second_detect_into_the_same_output_is_refused(trained, tmp_path):
    from signhunter.locks import output_lock

    root, model, _ = trained
    out = tmp_path / "d.parquet"
    with output_lock(out):  # another detect is writing it
        r = runner.invoke(build_app(), ["detect", str(root), "-o", str(out), "--model", str(model)])
    assert r.exit_code == 1 and "is writing d.parquet" in r.output
    assert len(r.output.strip().splitlines()) == 1 and not out.exists()


@pytest.fixture(scope="module")
def tiny_world(tmp_path_factory):
    root = tmp_path_factory.mktemp("camera_world")
    world_mod.write_world(root, n_segments=1, n_frames=2)
    return root


@pytest.mark.slow
def test_detect_names_the_camera_it_assumed_and_records_it(tiny_world, tmp_path):
    """The shipped model on a tiny world: the summary says which camera and where from; the
    table's metadata holds it."""
    from signhunter.tables import read_table

    base = ["detect", str(tiny_world), "--workers", "0", "--score-threshold", "0.05"]
    out = tmp_path / "d.parquet"
    r = runner.invoke(build_app(), [*base, "-o", str(out), "--hfov", "90"])
    assert r.exit_code == 0, r.output
    assert "camera 90.0 deg, f 96 px at 192x108 from --hfov" in r.output
    cam = read_table(out, "detections").attrs["signhunter"]["cameras"]["seg0"]
    assert cam["fx"] == pytest.approx(96.0) and cam["source"] == "--hfov"

    f = tmp_path / "camera.json"
    f.write_text(json.dumps({"width": 1920, "height": 1080, "fx": 1000}))
    r = runner.invoke(build_app(), [*base, "-o", str(tmp_path / "e.parquet"), "--camera", str(f)])
    assert r.exit_code == 0, r.output
    assert "f 100 px at 192x108 from --camera" in r.output  # scaled to the frames
    none = runner.invoke(build_app(), [*base, "-o", str(tmp_path / "n.parquet")])
    assert none.exit_code == 0, none.output
    assert "camera 65.0 deg, f 151 px at 192x108: the trained one, none given" in none.output


def test_a_bad_camera_is_one_line_before_any_work(tiny_world, tmp_path):
    f = tmp_path / "camera.json"
    f.write_text(json.dumps({"width": 1920, "height": 1080, "fx": 0}))
    argv = ["detect", str(tiny_world), "--workers", "0", "-o", str(tmp_path / "d.parquet")]
    r = runner.invoke(build_app(), [*argv, "--camera", str(f)])
    assert r.exit_code == 1 and len(r.output.strip().splitlines()) == 1
    assert f"{f}: bad camera file: fx: expected a finite number > 0, got 0" in " ".join(
        r.output.split()
    )
    both = runner.invoke(build_app(), [*argv, "--hfov", "90", "--camera", str(f)])
    assert both.exit_code == 2 and "not both" in both.output
    wide = runner.invoke(build_app(), [*argv, "--hfov", "180"])
    assert wide.exit_code == 2 and "expected degrees between 1 and 179" in wide.output
