"""Inference runtimes for the detector's dense part: torch, ONNX Runtime, OpenVINO.

A runtime is an object with one method, :meth:`run`: the normalised, resized, padded batch
``(N, 5, H, W)`` in, the head outputs the torch model's forward would produce out (a dict of
``cls_logits``, ``bbox_regression``, ``gps_regression``, pyramid levels concatenated; see
:mod:`signhunter.detect.export_dense`). :func:`detect_batch` is everything around it, in torch
and shared by every runtime: the coordinate channels, the transform, the anchors, decoding, NMS
and the mapping back to original pixels, so detections differ between runtimes only by the
dense part's numerics (the crop classifier and the offsets come after, in the stage).

``runtime_by_name(name)`` is the registry (``torch``, ``onnx``, ``openvino``, ``onnx-int8``);
:func:`load_runtime` makes one for a loaded model and its folder: the ONNX and OpenVINO ones use
the folder's export (``signhunter export-model``) or, when it has none, one made once into the
cache (:func:`export_dense.cached_dir`). ``onnxruntime`` and ``openvino`` are imported here
only when such a runtime is made.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from signhunter.detect import export_dense as ex
from signhunter.errors import ConfigError, ModelError
from signhunter.modelio import sha256_of

RUNTIMES = ("torch", "onnx", "openvino", "onnx-int8")


class TorchDense:
    """The dense part run by torch itself (the reference; the model's own modules)."""

    name = "torch"

    def __init__(self, model):
        self.model = model

    def run(self, batch):
        m = self.model
        return m.head(list(m.backbone(batch).values()))


class OnnxDense:
    """The ONNX export run by ONNX Runtime's CPU provider, ``threads`` intra-op threads
    (None or 0: its default, one per core)."""

    name = "onnx"

    def __init__(self, path: Path, threads: int | None = None):
        ort = ex.require("onnxruntime", f"--runtime {self.name}")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads or 0)
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        opts.log_severity_level = 3
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        except Exception as err:  # onnxruntime's own exception types (InvalidProtobuf, ...)
            raise ModelError(f"ONNX Runtime cannot read it ({_first_line(err)})", path) from None
        self.path = path

    def run(self, batch):
        import torch

        x = batch.detach().cpu().float().contiguous().numpy()
        outs = self.session.run(list(ex.OUTPUTS), {ex.INPUT: x})
        return {k: torch.from_numpy(v) for k, v in zip(ex.OUTPUTS, outs, strict=True)}


class OnnxInt8Dense(OnnxDense):
    """The int8 (static, QDQ) quantization of the ONNX export, by ONNX Runtime; see
    :mod:`signhunter.detect.quantize`. Never the default: it costs accuracy."""

    name = "onnx-int8"


class OpenVinoDense:
    """The OpenVINO IR export on OpenVINO's CPU plugin, float32 (no bf16 hint), ``threads``
    inference threads (None or 0: its default); compiled once per input shape, so each
    shape runs as a static graph."""

    name = "openvino"

    def __init__(self, path: Path, threads: int | None = None):
        ov = ex.require("openvino", "--runtime openvino")
        self.core = ov.Core()
        self.path = path
        self.config = {"INFERENCE_PRECISION_HINT": "f32", "PERFORMANCE_HINT": "LATENCY"}
        if threads:
            self.config["INFERENCE_NUM_THREADS"] = int(threads)
        self.compiled: dict[tuple, object] = {}  # input shape -> infer request

    def _request(self, shape: tuple):
        if shape not in self.compiled:
            try:
                model = self.core.read_model(str(self.path))
            except RuntimeError as err:
                raise ModelError(
                    f"OpenVINO cannot read it ({_first_line(err)})", self.path
                ) from None
            model.reshape({ex.INPUT: list(shape)})
            compiled = self.core.compile_model(model, "CPU", self.config)
            self.compiled[shape] = (compiled, compiled.create_infer_request())
        return self.compiled[shape]

    def run(self, batch):
        import torch

        x = batch.detach().cpu().float().contiguous().numpy()
        compiled, request = self._request(tuple(x.shape))
        request.infer({ex.INPUT: x})
        return {
            k: torch.from_numpy(request.get_tensor(compiled.output(k)).data.copy())
            for k in ex.OUTPUTS
        }


def _first_line(err: Exception) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


_REGISTRY = {
    "torch": TorchDense,
    "onnx": OnnxDense,
    "openvino": OpenVinoDense,
    "onnx-int8": OnnxInt8Dense,
}


def runtime_by_name(name: str):
    """The runtime class called ``name``; an unknown name is a one-line ConfigError."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(
            f"unknown runtime {name!r}: expected one of {', '.join(RUNTIMES)}"
        ) from None


def load_runtime(
    name: str,
    model,
    model_dir: str | Path,
    threads: int | None = None,
    device: str = "cpu",
    cache_dir: Path | None = None,
    on_export: Callable[[Path], None] | None = None,
):
    """The runtime ``name`` for ``model`` loaded from ``model_dir``. ``onnx`` / ``openvino`` /
    ``onnx-int8`` use the folder's export of these weights, else the cache's, else export
    once into the cache first (``on_export(path)`` is told); they run on the CPU only."""
    cls = runtime_by_name(name)
    model = detector_of(model)
    if cls is TorchDense:
        return TorchDense(model)
    if device != "cpu":
        raise ConfigError(
            f"--runtime {name} runs on the CPU: use --device cpu (or --runtime torch)"
        )
    fmt = "onnx" if name == "onnx-int8" else name
    ex.require("onnxruntime" if fmt == "onnx" else "openvino", f"--runtime {name}")
    model_dir = Path(model_dir)
    weights_sha = sha256_of(model_dir / ex.WEIGHTS_FILE)
    path, _ = ex.find_export(model_dir, name, weights_sha, cache_dir)
    if path is None:
        target = ex.cached_dir(weights_sha, cache_dir)
        if name == "onnx-int8":
            from signhunter.detect.quantize import quantize_export

            path = quantize_export(model, weights_sha, target)
        else:
            path = ex.export_dense(model, weights_sha, target, fmt)
        if on_export is not None:
            on_export(path)
    return cls(path, threads)


def export_id(dense) -> str:
    """The sha256 of the exported file a runtime runs ("" for torch and for no runtime): which
    export made the detections (an int8 export of another calibration is another network), so
    the parts of one are never resumed with another's, and the table's metadata names it."""
    path = getattr(dense, "path", None)
    return sha256_of(Path(path)) if path is not None else ""


def detector_of(model):
    """The GPSRetinaNet of a SignDetector (its ``detector``), or ``model`` itself."""
    return getattr(model, "detector", model)


def run_model(model, dense, images) -> list[dict]:
    """``model(images)`` (a SignDetector or a detector alone) with the dense part run by the
    runtime ``dense`` (None: the model's own forward): the detector's outputs, relabelled by the
    crop classifier of a two-stage model."""
    if dense is None:
        return model(images)
    outputs = detect_batch(detector_of(model), dense, images)
    classifier = getattr(model, "classifier", None)
    if classifier is not None:
        from signhunter.detect.sign_detector import relabel

        outputs = relabel(images, outputs, classifier)
    return outputs


def level_sizes(config, height: int, width: int) -> list[tuple[int, int]]:
    """``(h, w)`` of each pyramid level P{min}..P{max} for a padded input of ``height x width``:
    each stride-2 step of ResNet, the FPN's extra levels (P6/P7 by a stride-2 conv or pool)
    rounds up, so level l is ``ceil(size / 2**l)``."""
    return [
        (-(-height // 2**lvl), -(-width // 2**lvl))
        for lvl in range(config.min_level, config.max_level + 1)
    ]


def prepare(model, images):
    """``(image_list, original sizes)``: the coordinate channels appended, then the model's
    transform (normalise, resize by ``input_scale``, pad to a multiple of 32, batch)."""
    images = [model.with_coordinates(img) for img in images]
    original = [(int(img.shape[-2]), int(img.shape[-1])) for img in images]
    image_list, _ = model.transform(images)
    return image_list, original


def postprocess(model, image_list, head: dict, original, name: str = "") -> list[dict]:
    """The head outputs (levels concatenated) to each image's detections in original pixels:
    split by level, anchors, decoding, NMS (``model.postprocess_detections``), rescaling."""
    import torch

    batch = image_list.tensors
    sizes = level_sizes(model.config, batch.shape[-2], batch.shape[-1])
    total = head["cls_logits"].shape[1]
    per_level = [h * w for h, w in sizes]
    if total % sum(per_level):
        raise ConfigError(
            f"the {name} runtime gave {total} anchors for levels {sizes}: "
            "an export of another detector configuration"
        )
    counts = [n * (total // sum(per_level)) for n in per_level]
    device = batch.device
    split = {k: list(v.to(device).split(counts, dim=1)) for k, v in head.items()}
    maps = [
        torch.empty((batch.shape[0], 0, h, w), dtype=batch.dtype, device=device) for h, w in sizes
    ]
    anchors = model.anchor_generator(image_list, maps)
    split_anchors = [list(x.split(counts)) for x in anchors]
    detections = model.postprocess_detections(split, split_anchors, image_list.image_sizes)
    return model.transform.postprocess(detections, image_list.image_sizes, original)


def detect_batch(model, dense, images) -> list[dict]:
    """What ``model(images)`` returns in eval mode (``boxes, scores, labels, offsets`` per
    image, original pixels), with the dense part run by ``dense`` (a runtime)."""
    image_list, original = prepare(model, images)
    head = dense.run(image_list.tensors)
    return postprocess(model, image_list, head, original, dense.name)
