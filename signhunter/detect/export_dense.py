"""Exporting the detector's dense part to ONNX or OpenVINO IR, and finding an export again.

The dense part is the network from the normalised, resized, padded image batch ``(N, 5, H, W)``
(RGB normalised by the model's mean and std, the two coordinate channels, ``H`` and ``W``
multiples of 32: what ``GPSRetinaNet.transform`` makes) to the head outputs the torch model's
forward computes: ``cls_logits (N, A_total, K)``, ``bbox_regression (N, A_total, 4)`` and
``gps_regression (N, A_total, 2)``, all pyramid levels concatenated in torchvision's order.
Anchors, decoding, NMS, the crop classifier and the offsets stay in torch/numpy
(:mod:`signhunter.detect.runtime`), shared by every runtime.

An export is a file beside a small JSON header (``dense.onnx`` + ``dense.onnx.json``,
``dense.xml`` / ``dense.bin`` + ``dense.xml.json``) recording this format's version, the
sha256 of the ``model.safetensors`` it was made from and the input's shape policy (batch,
height and width dynamic). :func:`find_export` refuses, in one line, a header of another
version or of other weights; nothing is ever unpickled (ONNX and OpenVINO files are graphs and
tensors). ``onnx`` and ``openvino`` are dependencies, ``onnxruntime`` the ``runtime`` extra; all are
imported only when an export or a session is made.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
import warnings
from pathlib import Path

from signhunter import __version__
from signhunter.errors import ConfigError, ModelError
from signhunter.tables import atomic_write, atomic_write_text

EXPORT_FORMAT = "signhunter-dense"
EXPORT_VERSION = 1
FORMATS = ("onnx", "openvino")
FILES = {"onnx": "dense.onnx", "openvino": "dense.xml", "onnx-int8": "dense-int8.onnx"}
WEIGHTS_FILE = "model.safetensors"  # the detector's weights (signhunter.detect.weights)
INPUT = "images"
OUTPUTS = ("cls_logits", "bbox_regression", "gps_regression")
OPSET = 17
SAMPLE_SHAPE = (1, 5, 256, 320)  # traced at this size; batch, height and width stay dynamic
INSTALL = {  # how to get each package ``require`` may miss
    "onnxruntime": "pip install 'signhunter[runtime]' (or pip install onnxruntime)",
    "onnx": "pip install onnx (a dependency of signhunter: reinstall it)",
    "openvino": "pip install openvino (a dependency of signhunter: reinstall it)",
}


def header_path(export: Path) -> Path:
    """The JSON header beside an exported file (``dense.onnx`` -> ``dense.onnx.json``)."""
    return export.with_name(export.name + ".json")


def require(module: str, what: str):
    """``import module`` or a one-line ConfigError saying how to install it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ConfigError(f"{what} needs the {module} package: {INSTALL[module]}") from None


def dense_module(model):
    """The dense part of a :class:`GPSRetinaNet` as a module returning the three head outputs
    (a tuple in :data:`OUTPUTS` order): backbone + FPN + coordinate channels + the subnets."""
    import torch.nn as nn

    class Dense(nn.Module):
        def __init__(self, backbone, head):
            super().__init__()
            self.backbone, self.head = backbone, head

        def forward(self, images):
            out = self.head(list(self.backbone(images).values()))
            return tuple(out[k] for k in OUTPUTS)

    return Dense(model.backbone, model.head).eval()


def onnx_bytes(model) -> bytes:
    """The dense part of ``model`` as an ONNX graph (float32, opset 17, dynamic batch and size),
    traced on the CPU in inference mode; the model itself is left as it was."""
    import copy

    import torch

    require("onnx", "exporting to ONNX")
    dense = copy.deepcopy(dense_module(model)).cpu().float().eval()
    sample = torch.zeros(SAMPLE_SHAPE)
    dynamic = {INPUT: {0: "batch", 2: "height", 3: "width"}}
    dynamic |= {name: {0: "batch", 1: "anchors"} for name in OUTPUTS}
    buf = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        torch.onnx.export(
            dense,
            (sample,),
            buf,
            dynamo=False,
            input_names=[INPUT],
            output_names=list(OUTPUTS),
            dynamic_axes=dynamic,
            opset_version=OPSET,
            do_constant_folding=True,
        )
    return buf.getvalue()


def header_doc(fmt: str, file: Path, weights_sha: str, extra: dict | None = None) -> dict:
    return {
        "format": EXPORT_FORMAT,
        "format_version": EXPORT_VERSION,
        "signhunter_version": __version__,
        "runtime_format": fmt,
        "file": file.name,
        "file_bytes": file.stat().st_size,
        "weights_sha256": weights_sha,
        "input": {
            "name": INPUT,
            "shape": ["batch", 5, "height", "width"],
            "dtype": "float32",
            "policy": "dynamic batch, height and width; height and width multiples of 32 "
            "(the detector's transform pads to them); RGB normalised by the model's mean/std, "
            "then the two coordinate channels",
        },
        "outputs": list(OUTPUTS),
        "opset": OPSET,
        **(extra or {}),
    }


def export_dense(model, weights_sha: str, out_dir: str | Path, fmt: str = "onnx") -> Path:
    """Write the dense part of ``model`` (made from weights of sha256 ``weights_sha``) into
    ``out_dir`` as ``fmt`` (onnx or openvino), the header last; returns the exported file."""
    import torch

    if fmt not in FORMATS:
        raise ConfigError(f"unknown export format {fmt!r}: expected one of {', '.join(FORMATS)}")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ModelError(f"cannot create the export folder ({err.strerror})", out) from None
    target = out / FILES[fmt]
    data = onnx_bytes(model)
    if fmt == "onnx":
        atomic_write(target, lambda f: f.write(data))
    else:
        ov = require("openvino", "exporting to OpenVINO")
        with tempfile.TemporaryDirectory(dir=out) as tmp:
            src = Path(tmp) / "dense.onnx"
            src.write_bytes(data)
            ov_model = ov.convert_model(str(src))
            ov.save_model(ov_model, str(Path(tmp) / target.name), compress_to_fp16=False)
            bin_name = target.with_suffix(".bin").name
            os.replace(Path(tmp) / bin_name, out / bin_name)
            os.replace(Path(tmp) / target.name, target)
    extra = {"torch_version": torch.__version__}
    if fmt == "openvino":
        extra["bin_bytes"] = target.with_suffix(".bin").stat().st_size
    doc = header_doc(fmt, target, weights_sha, extra)
    atomic_write_text(header_path(target), json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return target


def read_header(export: Path) -> dict:
    """The checked header of an exported file: present, JSON, this format at this version."""
    hp = header_path(export)
    if not hp.is_file():
        raise ModelError(f"no header {hp.name} beside the export", export)
    try:
        doc = json.loads(hp.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ModelError(f"not valid JSON ({str(err).splitlines()[0]})", hp) from None
    if not isinstance(doc, dict) or doc.get("format") != EXPORT_FORMAT:
        raise ModelError(f"not a signhunter dense export (format is not {EXPORT_FORMAT!r})", hp)
    if doc.get("format_version") != EXPORT_VERSION:
        raise ModelError(
            f"export format version {doc.get('format_version')!r}; this signhunter "
            f"({__version__}) reads version {EXPORT_VERSION}",
            hp,
        )
    return doc


def rerun_hint(model_dir: Path, fmt: str) -> str:
    return f"run signhunter export-model {model_dir} --format {fmt}"


def check_export(export: Path, weights_sha: str, model_dir: Path, fmt: str) -> dict:
    """The header of ``export`` when it is a complete export of these weights; else one line
    naming the file and the command that makes a fitting one."""
    hint = rerun_hint(model_dir, fmt.replace("-int8", "") + (" --int8" if "int8" in fmt else ""))
    try:
        doc = read_header(export)
    except ModelError as err:
        raise ModelError(f"{err.message}; {hint}", err.path) from None
    if doc.get("weights_sha256") != weights_sha:
        raise ModelError(f"exported from other weights; {hint}", export)
    if not export.is_file() or export.stat().st_size != doc.get("file_bytes"):
        raise ModelError(f"missing or incomplete export; {hint}", export)
    weights = export.with_suffix(".bin")
    if "bin_bytes" in doc and (not weights.is_file() or weights.stat().st_size != doc["bin_bytes"]):
        raise ModelError(f"missing or incomplete export; {hint}", weights)
    return doc


def cache_root() -> Path:
    """Where exports made on the fly live: ``$SIGNHUNTER_CACHE``, else
    ``$XDG_CACHE_HOME/signhunter``, else ``~/.cache/signhunter``."""
    if os.environ.get("SIGNHUNTER_CACHE"):
        return Path(os.environ["SIGNHUNTER_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "signhunter"


def cached_dir(weights_sha: str, cache_dir: Path | None = None) -> Path:
    """The cache folder of the exports of one set of weights (named by their sha256)."""
    return Path(cache_dir if cache_dir is not None else cache_root()) / "dense" / weights_sha


def find_export(model_dir: Path, fmt: str, weights_sha: str, cache_dir: Path | None = None):
    """``(path, header)`` of the ``fmt`` export for the folder's weights: the model folder's own
    (refused in one line when it is of other weights or another version), else the cache's,
    else ``(None, None)``."""
    own = Path(model_dir) / FILES[fmt]
    if own.exists() or header_path(own).exists():
        return own, check_export(own, weights_sha, Path(model_dir), fmt)
    cached = cached_dir(weights_sha, cache_dir) / FILES[fmt]
    if header_path(cached).is_file():
        return cached, check_export(cached, weights_sha, Path(model_dir), fmt)
    return None, None
