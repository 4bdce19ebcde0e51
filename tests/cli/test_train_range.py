"""`signhunter train range` and `detect --offsets`: the size prior from the CLI, end to end."""

from __future__ import annotations

import json
import shutil

import detect_world as world_mod
import numpy as np
import pytest
from cli_helpers import trained_detector
from typer.testing import CliRunner

from signhunter.cli.app import build_app

runner = CliRunner()
DETECT = ["--score-threshold", "0", "--workers", "0", "--threads", "1"]


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("range_world")
    world_mod.write_world(root, n_segments=2, n_frames=3)
    model, _ = trained_detector(root, "--steps", "1", "--eval-frames", "1")
    return root, model


def _detect(root, model, out, *extra):
    result = runner.invoke(
        build_app(), ["detect", str(root), "-o", str(out), "--model", str(model), *DETECT, *extra]
    )
    return result


def _truth_detections(root, out):
    from signhunter.geo import position_to_offset
    from signhunter.io.segments import read_survey
    from signhunter.tables import DETECTIONS, write_table

    survey = read_survey([root])
    d = survey.annotations.reset_index(drop=True).copy()
    fwd, left = position_to_offset(d.camera_lat, d.camera_lon, d.camera_heading, d.lat, d.lon)
    d["y2"] = d["y2"] + 1.0
    d["detection_id"] = np.arange(len(d))
    d["score"], d["forward_m"], d["left_m"] = 0.9, fwd * 1.2, left
    meta = {"segments": {k: str(v) for k, v in survey.roots.items()}, "offsets": "network"}
    write_table(d[DETECTIONS.names], out, "detections", metadata=meta)


@pytest.mark.slow
def test_train_range_then_detect_fuses_and_records_it(world, tmp_path):
    from signhunter.tables import read_table

    root, trained = world
    model = tmp_path / "model"
    shutil.copytree(trained, model)
    net = tmp_path / "net.parquet"
    result = _detect(root, model, net)
    assert result.exit_code == 0, result.output
    assert "(network offsets;" in result.output  # auto, and no range.json yet
    # the untrained detector's boxes miss the signs: measure on truth boxes 1 px taller
    truth = tmp_path / "truth-dets.parquet"
    _truth_detections(root, truth)
    result = runner.invoke(
        build_app(),
        ["train", "range", str(root), "--out", str(model), "--min-count", "1",
         "--detections", str(truth)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "size prior from" in result.output and "measured on" in result.output
    doc = json.loads((model / "range.json").read_text())
    assert doc["provenance"]["command"].startswith(f"signhunter train range {root}")
    assert doc["model"]["focal_px"] == pytest.approx(world_mod.FOCAL, rel=0.05)
    noise = doc["provenance"]["noise"]
    assert noise["rel_sigma_network"] == pytest.approx(1.4826 * np.log(1.2), rel=1e-3)
    assert noise["height_bias"] > 0  # every box 1 px taller

    fused = tmp_path / "fused.parquet"
    result = _detect(root, model, fused)
    assert result.exit_code == 0, result.output
    a, b = read_table(net, "detections"), read_table(fused, "detections")
    assert b.attrs["signhunter"]["offsets"] == "fused"
    assert a.attrs["signhunter"]["offsets"] == "network"
    # the same boxes; the offsets (and so the positions) are the fused ones
    np.testing.assert_array_equal(a[["x1", "y1", "x2", "y2"]], b[["x1", "y1", "x2", "y2"]])
    assert not np.allclose(a["forward_m"], b["forward_m"])
    # the model's identity changed with range.json: no part of the first run is reused
    assert "reused" not in result.output

    size = tmp_path / "size.parquet"
    assert _detect(root, model, size, "--offsets", "size").exit_code == 0
    s = read_table(size, "detections")
    # no camera given: 65 degrees across these 192 px frames (f = 96 / tan 32.5 deg), and the
    # box heights measured in the pixels of the prior's own focal length (its focal_px)
    f_camera = (world_mod.W / 2) / np.tan(np.radians(65.0 / 2))
    h = (s["y2"] - s["y1"]).to_numpy() * doc["model"]["focal_px"] / f_camera
    h = np.maximum(h, 1.0) * np.exp(-doc["model"]["config"]["height_bias"])
    k = np.array([doc["model"]["k"].get(c, doc["model"]["k_default"]) for c in s["label"]])
    np.testing.assert_allclose(s["forward_m"], k / h, rtol=1e-5)

    # measuring the network's error on fused offsets is refused, by name
    result = runner.invoke(
        build_app(), ["train", "range", str(root), "--out", str(model), "--detections", str(fused)]
    )
    assert result.exit_code == 1 and "fused offsets" in result.output
    assert "Traceback" not in result.output


def test_size_offsets_without_a_range_model_is_one_line(world, tmp_path):
    root, model = world
    result = _detect(root, model, tmp_path / "d.parquet", "--offsets", "size")
    assert result.exit_code == 2 and "range.json" in result.output  # a configuration error
    result = _detect(root, model, tmp_path / "d.parquet", "--offsets", "lidar")
    assert result.exit_code == 2 and "expected one of auto, fused, network, size" in result.output


def test_train_range_needs_a_detector_folder_and_annotations(world, tmp_path):
    root, model = world
    result = runner.invoke(build_app(), ["train", "range", str(root), "--out", str(tmp_path)])
    assert result.exit_code == 1 and "missing model.safetensors" in result.output
