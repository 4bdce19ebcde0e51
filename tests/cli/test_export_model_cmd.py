"""``signhunter export-model`` and ``detect --runtime``: the export lands in the model folder
with its header, detect runs on it, and a stale export or an unknown name is one line."""

from __future__ import annotations

import json

import detect_world as world_mod
import pytest
from typer.testing import CliRunner

from signhunter.cli.app import build_app

runner = CliRunner()


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(world of 1 segment x 2 frames, a folder of a tiny random detector)."""
    import torch

    from signhunter.detect.builders import build_model
    from signhunter.detect.weights import save_model

    root = tmp_path_factory.mktemp("export_world")
    world_mod.write_world(root, n_segments=1, n_frames=2)
    torch.manual_seed(0)
    folder = tmp_path_factory.mktemp("export_model")
    save_model(build_model(world_mod.tiny_config()).eval(), folder)
    return root, folder


def _detect(root, folder, out, *extra):
    args = ["detect", str(root), "--model", str(folder), "-o", str(out), "--workers", "0"]
    return runner.invoke(build_app(), [*args, "--threads", "1", "--score-threshold", "0.2", *extra])


def _export(folder, fmt):
    """``signhunter export-model FOLDER --format FMT``, asserted to succeed: its output."""
    result = runner.invoke(build_app(), ["export-model", str(folder), "--format", fmt])
    assert result.exit_code == 0, result.output
    return result.output


def test_export_onnx_then_detect_with_it(tiny, tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    from signhunter.modelio import sha256_of
    from signhunter.tables import read_table

    root, folder = tiny
    assert "dense.onnx, dense.onnx.json" in _export(folder, "onnx")
    doc = json.loads((folder / "dense.onnx.json").read_text())
    assert doc["weights_sha256"] == sha256_of(folder / "model.safetensors")
    assert doc["format_version"] == 1 and doc["file"] == "dense.onnx"
    runs = {}
    for name in ("torch", "onnx"):
        r = _detect(root, folder, tmp_path / f"{name}.parquet", "--runtime", name)
        assert r.exit_code == 0, r.output
        assert "exported the dense part" not in r.output  # the folder's own export
        runs[name] = read_table(tmp_path / f"{name}.parquet", "detections")
    assert runs["onnx"].attrs["signhunter"]["runtime"] == "onnx"
    assert len(runs["onnx"]) == len(runs["torch"])
    cols = ["x1", "y1", "x2", "y2"]
    assert (runs["onnx"][cols] - runs["torch"][cols]).abs().to_numpy().max(initial=0) <= 0.05


def test_export_openvino_writes_the_ir_and_its_header(tiny, tmp_path):
    pytest.importorskip("openvino")
    pytest.importorskip("onnx")
    root, folder = tiny
    _export(folder, "openvino")
    for name in ("dense.xml", "dense.bin", "dense.xml.json"):
        assert (folder / name).is_file(), name
    assert json.loads((folder / "dense.xml.json").read_text())["runtime_format"] == "openvino"
    r = _detect(root, folder, tmp_path / "ov.parquet", "--runtime", "openvino")
    assert r.exit_code == 0, r.output
    assert "exported the dense part" not in r.output


def test_detect_refuses_an_export_of_other_weights(tiny, tmp_path):
    pytest.importorskip("onnxruntime")
    import shutil

    root, folder = tiny
    other = tmp_path / "model"
    shutil.copytree(folder, other)
    doc = {"format": "signhunter-dense", "format_version": 1, "weights_sha256": "0" * 64}
    (other / "dense.onnx").write_bytes(b"x")
    (other / "dense.onnx.json").write_text(json.dumps(doc))
    r = _detect(root, other, tmp_path / "d.parquet", "--runtime", "onnx")
    assert r.exit_code == 1
    assert "dense.onnx: exported from other weights; run signhunter export-model" in r.output


def test_unknown_names_are_answered(tiny, tmp_path):
    root, folder = tiny
    r = _detect(root, folder, tmp_path / "d.parquet", "--runtime", "tensorrt")
    assert r.exit_code == 2 and "expected one of auto, torch, onnx, openvino" in r.output
    r = runner.invoke(build_app(), ["export-model", str(folder), "--format", "tflite"])
    assert r.exit_code == 2 and "expected one of onnx, openvino" in r.output
    r = runner.invoke(build_app(), ["export-model", str(folder), "--format", "openvino", "--int8"])
    assert r.exit_code == 2 and "give --format onnx" in r.output


@pytest.mark.slow
def test_int8_export_then_detect_with_it(tiny, tmp_path):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    root, folder = tiny
    args = ["export-model", str(folder), "--int8", "--calibration", str(root)]
    result = runner.invoke(build_app(), [*args, "--calibration-frames", "2"])
    assert result.exit_code == 0, result.output
    assert "dense-int8.onnx, dense-int8.onnx.json" in result.output
    doc = json.loads((folder / "dense-int8.onnx.json").read_text())
    assert (
        doc["runtime_format"] == "onnx-int8" and len(doc["quantization"]["calibration_frames"]) == 2
    )
    r = _detect(root, folder, tmp_path / "int8.parquet", "--runtime", "onnx-int8")
    assert r.exit_code == 0, r.output
