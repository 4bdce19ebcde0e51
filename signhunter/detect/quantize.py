"""int8 post-training static quantization of the ONNX dense part (``--runtime onnx-int8``).

ONNX Runtime's ``quantize_static`` in QDQ form, the convolutions only and not the subnets' last
ones (:func:`output_convs`): weights int8 per output channel, activations uint8 with ranges
from a calibration pass (MinMax) over crops of real or synthetic frames, each crop prepared as
the detector prepares a frame (normalised RGB, and the two coordinate channels of where the
crop sits in its frame, so the coordinate ranges are the full frame's). Calibrating on crops
(``CROP``) keeps the pass's memory small. The result is deterministic for the same frames.

Never the default: it costs accuracy (docs/benchmarks.md measures how much, and its speed).
"""

from __future__ import annotations

import json
import logging
import tempfile
from pathlib import Path

from signhunter.detect import export_dense as ex

CROP = (384, 640)  # height, width of the calibration crops (multiples of 32)
CROPS_PER_FRAME = 2


def calibration_frames(sources, n_frames: int, workdir: Path) -> list[Path]:
    """Up to ``n_frames`` JPEG/PNG paths from ``sources`` (folders, searched recursively, in
    name order, spread evenly); without sources, a small synthetic world made in ``workdir``
    (town, rural and highway, 1920x1080)."""
    from signhunter.errors import InputError

    paths: list[Path] = []
    for src in sources or ():
        src = Path(src)
        if not src.exists():
            raise InputError("--calibration: no such file or folder", src)
        found = [src] if src.is_file() else sorted(src.rglob("*"))
        images = [p for p in found if p.suffix.lower() in (".jpg", ".jpeg", ".png", ".ppm")]
        if not images:
            raise InputError("--calibration: no JPEG or PNG image here", src)
        paths += images
    if not sources:
        from signhunter.synth.config import SynthConfig
        from signhunter.synth.generate import generate

        per = max(1, -(-n_frames // 3))
        generate(SynthConfig(segments=3, frames=per, seed=31, environment="mixed"), workdir)
        paths = sorted(workdir.glob("*/JPEGImages/*.jpg"))
    step = max(1, len(paths) // max(1, n_frames))
    return paths[::step][:n_frames]


def calibration_batches(model, paths) -> list:
    """The calibration inputs: ``CROPS_PER_FRAME`` crops of each frame as (1, 5, h, w) float32
    arrays, normalised and with the crop's full-frame coordinate channels."""
    import numpy as np
    import torch

    from signhunter.detect.data import read_rgb
    from signhunter.detect.model import coordinate_channels

    rng = np.random.default_rng(0)
    out = []
    for p in paths:
        img = torch.from_numpy(read_rgb(p)).permute(2, 0, 1).float() / 255
        h, w = img.shape[-2:]
        ch, cw = min(CROP[0], h // 32 * 32), min(CROP[1], w // 32 * 32)
        for _ in range(CROPS_PER_FRAME):
            y0 = int(rng.integers(0, h - ch + 1))
            x0 = int(rng.integers(0, w - cw + 1))
            crop = img[:, y0 : y0 + ch, x0 : x0 + cw]
            coords = coordinate_channels(ch, cw, x0, y0, w, h)
            x = torch.cat([crop, coords])
            x = model.transform.normalize(x)
            out.append(x[None].numpy().astype(np.float32))
    return out


def output_convs(path: Path) -> list[str]:
    """The names of the subnets' last convolutions (the logits, box and GPS outputs): kept in
    float32, so scores, boxes and offsets are not rounded to 256 steps."""
    import onnx

    graph = onnx.load(str(path)).graph
    last = ("cls_logits", "bbox_reg", "gps_reg")
    return [n.name for n in graph.node if n.op_type == "Conv" and any(k in n.name for k in last)]


def quantize_export(
    model, weights_sha: str, out_dir: str | Path, sources=(), n_frames: int = 8
) -> Path:
    """Write ``dense-int8.onnx`` (+ header) of ``model``'s dense part into ``out_dir``,
    calibrated on ``n_frames`` frames of ``sources`` (default: a small synthetic world)."""
    import torch

    from signhunter.tables import atomic_write, atomic_write_text

    q = ex.require("onnxruntime.quantization", "int8 quantization")
    ex.require("onnx", "int8 quantization")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    target = out / ex.FILES["onnx-int8"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        paths = calibration_frames(sources, n_frames, tmp / "world")
        batches = calibration_batches(model, paths)
        src = tmp / "dense.onnx"
        src.write_bytes(ex.onnx_bytes(model))

        class Reader(q.CalibrationDataReader):
            def __init__(self):
                self.items = iter({ex.INPUT: b} for b in batches)

            def get_next(self):
                return next(self.items, None)

        dst = tmp / "int8.onnx"
        root = logging.getLogger()
        level = root.level
        root.setLevel(logging.ERROR)  # its advice to pre-process, on the root logger
        try:
            q.quantize_static(
                str(src),
                str(dst),
                Reader(),
                quant_format=q.QuantFormat.QDQ,
                per_channel=True,
                activation_type=q.QuantType.QUInt8,  # u8 x s8: the fast int8 kernels on x86
                weight_type=q.QuantType.QInt8,
                calibrate_method=q.CalibrationMethod.MinMax,
                op_types_to_quantize=["Conv"],
                nodes_to_exclude=output_convs(src),
            )
        finally:
            root.setLevel(level)
        data = dst.read_bytes()
    atomic_write(target, lambda f: f.write(data))

    extra = {
        "torch_version": torch.__version__,
        "quantization": {
            "kind": "static int8 QDQ, per-channel weights, MinMax activations",
            "calibration_frames": [str(p) for p in paths],
            "crops_per_frame": CROPS_PER_FRAME,
            "crop": list(CROP),
        },
    }
    doc = ex.header_doc("onnx-int8", target, weights_sha, extra)
    atomic_write_text(ex.header_path(target), json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return target
