"""The dense part's runtimes (signhunter.detect.runtime): torch is the model's own forward, ONNX
Runtime and OpenVINO give the same detections within the stated tolerances, and an export of
other weights or of another version is refused in one line.

Tolerances (docs/benchmarks.md): on the shipped model the runtimes differ from torch by at
most ~4e-4 px in a box and ~1e-5 in a score (float32 kernels summing in another order); the
tests allow BOX_PX and SCORE, about two orders of magnitude above that, and the same count at
the threshold.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

BOX_PX = 0.05
SCORE = 1e-3
OFFSET_M = 0.01
THRESHOLD = 0.3  # the candidates' cut in these tests (more boxes to compare than detect's 0.5)


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    """(detector, model folder, three 384x256 crops of a synthetic 1920x1080 town frame,
    centred on signs, as (3, H, W) floats)."""
    import pandas as pd
    import torch

    from signhunter.detect.data import read_rgb
    from signhunter.detect.runtime import detector_of
    from signhunter.detect.weights import load_model
    from signhunter.synth.config import SynthConfig
    from signhunter.synth.generate import generate

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("rt_world")
    generate(SynthConfig(segments=1, frames=2, seed=7, environment="town"), root)
    ann = pd.read_parquet(root / "truth" / "annotations.parquet")
    ann = ann[(ann.y2 - ann.y1) > 14].sort_values(["frame", "x1"]).iloc[::3][:3]
    crops = []
    for row in ann.itertuples():
        img = read_rgb(root / row.segment / row.image)
        cx, cy = int((row.x1 + row.x2) / 2), int((row.y1 + row.y2) / 2)
        x0 = int(np.clip(cx - 192, 0, img.shape[1] - 384))
        y0 = int(np.clip(cy - 128, 0, img.shape[0] - 256))
        crop = np.ascontiguousarray(img[y0 : y0 + 256, x0 : x0 + 384])
        crops.append(torch.from_numpy(crop).permute(2, 0, 1).float() / 255)
    model, info = load_model()
    detector = detector_of(model)
    detector.score_thresh = THRESHOLD
    yield detector, info.path, crops
    torch.set_num_threads(threads)


def _reference(detector, crops):
    import torch

    with torch.inference_mode():
        return detector(crops)


def _assert_same_detections(ref, out):
    from scipy.optimize import linear_sum_assignment

    for a, b in zip(ref, out, strict=True):
        assert len(a["boxes"]) == len(b["boxes"])
        assert (a["scores"] >= 0.5).sum() == (b["scores"] >= 0.5).sum()
        if not len(a["boxes"]):
            continue
        cost = np.abs(a["boxes"].numpy()[:, None] - b["boxes"].numpy()[None]).sum(-1)
        i, j = linear_sum_assignment(cost)
        assert np.abs(a["boxes"].numpy()[i] - b["boxes"].numpy()[j]).max() <= BOX_PX
        assert np.abs(a["scores"].numpy()[i] - b["scores"].numpy()[j]).max() <= SCORE
        assert np.abs(a["offsets"].numpy()[i] - b["offsets"].numpy()[j]).max() <= OFFSET_M
        assert (a["labels"].numpy()[i] == b["labels"].numpy()[j]).all()


def test_unknown_runtime_is_answered_with_the_names():
    from signhunter.detect.config import DetectConfig
    from signhunter.detect.runtime import runtime_by_name
    from signhunter.errors import ConfigError

    with pytest.raises(ConfigError, match="expected one of auto, torch, onnx, openvino"):
        runtime_by_name("tensorrt")
    with pytest.raises(ConfigError, match="unknown runtime 'tvm'"):
        DetectConfig(runtime="tvm")


def test_auto_is_openvino_on_the_cpu_where_it_imports_and_torch_elsewhere(monkeypatch):
    import importlib.util

    from signhunter.detect.config import DetectConfig
    from signhunter.detect.runtime import resolve_runtime
    from signhunter.errors import ConfigError

    assert DetectConfig().runtime == "auto"
    assert resolve_runtime("auto", "cpu") == "openvino"  # make install installs it
    assert resolve_runtime("auto", "cuda") == "torch"
    for name in ("torch", "onnx", "openvino", "onnx-int8"):
        assert resolve_runtime(name, "cpu") == name  # a named runtime is itself
    with pytest.raises(ConfigError, match="unknown runtime 'tvm'"):
        resolve_runtime("tvm")
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "openvino" else real(n, *a)
    )
    assert resolve_runtime("auto", "cpu") == "torch"  # a plain install without OpenVINO


@pytest.mark.parametrize("size", [(120, 160), (101, 133), (257, 64)])
def test_level_sizes_are_the_backbones(tiny_model, size):
    import torch

    from signhunter.detect.runtime import level_sizes

    image_list, _ = tiny_model.transform([tiny_model.with_coordinates(torch.rand(3, *size))])
    with torch.inference_mode():
        feats = tiny_model.backbone(image_list.tensors)
    h, w = image_list.tensors.shape[-2:]
    assert level_sizes(tiny_model.config, h, w) == [tuple(f.shape[-2:]) for f in feats.values()]


def test_torch_runtime_is_the_models_own_forward(tiny_model):
    import torch

    from signhunter.detect.runtime import TorchDense, detect_batch

    torch.manual_seed(1)
    images = [torch.rand(3, 120, 160), torch.rand(3, 100, 150)]
    tiny_model.score_thresh = 0.0
    with torch.inference_mode():
        ref = tiny_model(images)
        out = detect_batch(tiny_model, TorchDense(tiny_model), images)
    for a, b in zip(ref, out, strict=True):
        assert a.keys() == b.keys()
        assert all(torch.equal(a[k], b[k]) for k in a)


@pytest.fixture(scope="module")
def onnx_runtime(shipped, tmp_path_factory):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    from signhunter.detect.runtime import load_runtime

    detector, model_dir, _ = shipped
    cache = tmp_path_factory.mktemp("rt_cache")
    made = []
    dense = load_runtime("onnx", detector, model_dir, 1, cache_dir=cache, on_export=made.append)
    return dense, cache, made


def test_onnx_gives_torchs_detections(shipped, onnx_runtime):
    from signhunter.detect.runtime import detect_batch

    detector, _, crops = shipped
    dense, _, _ = onnx_runtime
    ref = _reference(detector, crops)
    assert sum(len(r["boxes"]) for r in ref) >= 3  # the crops hold signs the model finds
    _assert_same_detections(ref, detect_batch(detector, dense, crops))


def test_onnx_export_is_made_once_into_the_cache(shipped, onnx_runtime):
    from signhunter.detect.export_dense import header_path
    from signhunter.detect.runtime import load_runtime

    detector, model_dir, _ = shipped
    _, cache, made = onnx_runtime
    if not made:
        pytest.skip("the model folder has its own export")
    again = []
    load_runtime("onnx", detector, model_dir, 1, cache_dir=cache, on_export=again.append)
    assert len(made) == 1 and not again and made[0].parent.parent.parent == cache
    doc = json.loads(header_path(made[0]).read_text())
    assert doc["format"] == "signhunter-dense" and doc["runtime_format"] == "onnx"
    assert doc["input"]["shape"] == ["batch", 5, "height", "width"]


def test_openvino_gives_torchs_detections(shipped, onnx_runtime):
    pytest.importorskip("openvino")
    from signhunter.detect.runtime import OpenVinoDense, detect_batch

    detector, _, crops = shipped
    dense, cache, _ = onnx_runtime
    # OpenVINO reads the ONNX graph as it reads its IR (export-model --format openvino is
    # tested in tests/cli); batch of two and one, two compiled shapes
    ov = OpenVinoDense(dense.path, threads=1)
    ref = _reference(detector, crops)
    out = detect_batch(detector, ov, crops[:2]) + detect_batch(detector, ov, crops[2:])
    _assert_same_detections(ref, out)
    # threads never pinned: two 1-thread processes pinned alike would share one core
    for compiled, _ in ov.compiled.values():
        assert compiled.get_property("ENABLE_CPU_PINNING") is False


def _fake_folder(tmp_path, weights=b"weights", header_sha=None, version=1):
    from signhunter.modelio import sha256_of

    (tmp_path / "model.safetensors").write_bytes(weights)
    (tmp_path / "dense.onnx").write_bytes(b"graph")
    sha = sha256_of(tmp_path / "model.safetensors")
    doc = {
        "format": "signhunter-dense",
        "format_version": version,
        "weights_sha256": header_sha or sha,
        "file_bytes": 5,
    }
    (tmp_path / "dense.onnx.json").write_text(json.dumps(doc))
    return sha


def test_export_of_other_weights_is_refused_in_one_line(tmp_path):
    from signhunter.detect.export_dense import find_export
    from signhunter.errors import ModelError

    sha = _fake_folder(tmp_path, header_sha="0" * 64)
    with pytest.raises(ModelError) as err:
        find_export(tmp_path, "onnx", sha)
    msg = str(err.value)
    assert "dense.onnx: exported from other weights; run signhunter export-model" in msg
    assert "--format onnx" in msg and "\n" not in msg


def test_export_of_another_version_is_refused(tmp_path):
    from signhunter.detect.export_dense import find_export
    from signhunter.errors import ModelError

    sha = _fake_folder(tmp_path, version=99)
    with pytest.raises(ModelError, match="export format version 99; .* reads version 1; run"):
        find_export(tmp_path, "onnx", sha)


def test_fitting_header_is_accepted_and_cache_is_not_looked_at(tmp_path):
    from signhunter.detect.export_dense import find_export

    sha = _fake_folder(tmp_path)
    path, doc = find_export(tmp_path, "onnx", sha, cache_dir=tmp_path / "nowhere")
    assert path == tmp_path / "dense.onnx" and doc["weights_sha256"] == sha
    assert find_export(tmp_path, "openvino", sha, cache_dir=tmp_path / "c") == (None, None)


def test_without_the_package_the_runtime_says_how_to_install(tmp_path, monkeypatch, tiny_model):
    import sys

    from signhunter.detect.runtime import load_runtime
    from signhunter.errors import ConfigError

    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # import fails
    with pytest.raises(
        ConfigError, match=r"needs the onnxruntime package: pip install 'signhunter\[runtime\]'"
    ):
        load_runtime("onnx", tiny_model, tmp_path)
    with pytest.raises(ConfigError, match="runs on the CPU"):
        load_runtime("openvino", tiny_model, tmp_path, device="cuda")


def test_unreadable_export_is_one_line(tmp_path):
    pytest.importorskip("onnxruntime")
    from signhunter.detect.runtime import OnnxDense
    from signhunter.errors import ModelError

    (tmp_path / "dense.onnx").write_bytes(b"not a graph")
    with pytest.raises(ModelError, match="ONNX Runtime cannot read it") as err:
        OnnxDense(tmp_path / "dense.onnx")
    assert "\n" not in str(err.value)


def test_export_id_is_the_sha256_of_the_file_a_runtime_runs(onnx_runtime):
    """What detect puts in its run key and metadata (``runtime_export_sha256``) for a runtime:
    two exports (another int8 calibration is another network) never share resumed parts."""
    import hashlib

    from signhunter.detect.runtime import TorchDense, export_id

    dense, _, _ = onnx_runtime
    assert export_id(dense) == hashlib.sha256(dense.path.read_bytes()).hexdigest()
    assert export_id(None) == "" and export_id(TorchDense(object())) == ""


def test_mixed_precision_runs_the_torch_dense_part_in_bf16_and_hands_on_float32(tiny_model):
    import torch

    from signhunter.detect.runtime import TorchDense, prepare

    torch.manual_seed(2)
    image_list, _ = prepare(tiny_model, [torch.rand(3, 120, 160), torch.rand(3, 96, 128)])
    with torch.inference_mode():
        full = TorchDense(tiny_model).run(image_list.tensors)
        half = TorchDense(tiny_model, "bf16").run(image_list.tensors)
    for k, ref in full.items():
        assert half[k].dtype == torch.float32 and half[k].shape == ref.shape
        assert not torch.equal(half[k], ref)  # it did run in bf16 (8 bits of mantissa)
        # bf16 keeps about 3 significant digits: within a few per cent of the outputs' scale
        assert float((half[k] - ref).abs().max()) <= 0.05 * float(ref.abs().max()) + 0.05


def test_precision_is_checked_and_is_the_torch_runtimes_own(tmp_path, tiny_model):
    from signhunter.detect.config import DetectConfig
    from signhunter.detect.parts import run_key
    from signhunter.detect.runtime import load_runtime, resolve_runtime
    from signhunter.errors import ConfigError

    with pytest.raises(ConfigError, match="precision .int4.: expected one of bf16, fp16, fp32"):
        DetectConfig(precision="int4")
    with pytest.raises(ConfigError, match="fp16 runs on a GPU"):
        load_runtime("torch", tiny_model, tmp_path, precision="fp16")
    with pytest.raises(ConfigError, match="is the torch runtime's"):
        load_runtime("openvino", tiny_model, tmp_path, precision="bf16")
    assert resolve_runtime("auto", "cpu", "bf16") == "torch"  # mixed precision: torch
    assert load_runtime("auto", tiny_model, tmp_path, precision="bf16").precision == "bf16"
    import pandas as pd

    frames = pd.DataFrame(
        {"segment": ["s"], "image": ["a.jpg"], "frame": [0], "camera_lat": [0.0],
         "camera_lon": [0.0], "camera_heading": [0.0]}
    )  # fmt: skip
    fp32 = run_key(frames, "m", DetectConfig(runtime="torch"), ["a"])
    assert run_key(frames, "m", DetectConfig(runtime="torch", precision="bf16"), ["a"]) != fp32
