"""Inference runtimes for the detector's dense part: torch, ONNX Runtime, OpenVINO.

A runtime is an object with one method, :meth:`run`: the normalised, resized, padded batch
``(N, 5, H, W)`` in, the head outputs the torch model's forward would produce out (a dict of
``cls_logits``, ``bbox_regression``, ``gps_regression``, pyramid levels concatenated; see
:mod:`signhunter.detect.export_dense`). :func:`detect_batch` is everything around it, in torch
and shared by every runtime: the coordinate channels, the transform, the anchors, decoding, NMS
and the mapping back to original pixels, so detections differ between runtimes only by the
dense part's numerics (the crop classifier and the offsets come after, in the stage).

``runtime_by_name(name)`` is the registry (``torch``, ``onnx``, ``openvino``, ``onnx-int8``);
``auto``, the default, is :func:`resolve_runtime`: OpenVINO on the CPU where it is installed
(the same detections as torch within 4e-4 px, 1.3-1.4x faster end to end, docs/benchmarks.md),
torch elsewhere (a GPU, or no OpenVINO);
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

RUNTIMES = ("auto", "torch", "onnx", "openvino", "onnx-int8")


class TorchDense:
    """The dense part run by torch itself (the reference; the model's own modules), in float32
    or, with ``precision`` ``fp16``/``bf16``, under :func:`torch.autocast` on the batch's device
    (mixed precision: convolutions in the half type, the outputs handed on in float32)."""

    name = "torch"

    def __init__(self, model, precision: str = "fp32"):
        self.model = model
        self.precision = precision

    def run(self, batch):
        m = self.model
        if self.precision == "fp32":
            return m.head(list(m.backbone(batch).values()))
        import torch

        dtype = torch.float16 if self.precision == "fp16" else torch.bfloat16
        with torch.autocast(batch.device.type, dtype=dtype):
            out = m.head(list(m.backbone(batch).values()))
        return {k: v.float() for k, v in out.items()}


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
    inference threads (None or 0: its default), threads not pinned to cores; compiled once per
    input shape, so each shape runs as a static graph."""

    name = "openvino"

    def __init__(self, path: Path, threads: int | None = None):
        ov = ex.require("openvino", "--runtime openvino")
        self.core = ov.Core()
        self.path = path
        # no pinning: OpenVINO would pin each process's threads to the first cores, so two
        # 1-thread processes (Ray actors, or detect runs side by side) would share one core
        # and run at half speed (benchmarks/ray_engine.py: 0.50x); alone it changes nothing
        self.config = {
            "INFERENCE_PRECISION_HINT": "f32",
            "PERFORMANCE_HINT": "LATENCY",
            "ENABLE_CPU_PINNING": False,
        }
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


def resolve_runtime(name: str, device: str = "cpu", precision: str = "fp32") -> str:
    """The runtime ``name`` stands for on ``device``: itself, or for ``auto`` ``openvino`` on
    the CPU in float32 when the openvino package is importable, else ``torch`` (a GPU, mixed
    precision, no OpenVINO). Resolved before a run's key and metadata are written, so they name
    what ran the network."""
    import importlib.util

    runtime_by_name(name)
    if name != "auto":
        return name
    if device == "cpu" and precision == "fp32" and importlib.util.find_spec("openvino") is not None:
        return "openvino"
    return "torch"


def runtime_by_name(name: str):
    """The runtime class called ``name`` (``auto``: None, see :func:`resolve_runtime`); an
    unknown name is a one-line ConfigError."""
    if name == "auto":
        return None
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
    precision: str = "fp32",
):
    """The runtime ``name`` for ``model`` loaded from ``model_dir``. ``onnx`` / ``openvino`` /
    ``onnx-int8`` use the folder's export of these weights, else the cache's, else export
    once into the cache first (``on_export(path)`` is told); they run on the CPU only.
    ``auto`` is resolved first (:func:`resolve_runtime`); ``precision`` (fp16, bf16: mixed
    precision) is the torch runtime's only."""
    name = resolve_runtime(name, device, precision)
    cls = runtime_by_name(name)
    model = detector_of(model)
    if cls is TorchDense:
        if precision == "fp16" and device == "cpu":
            raise ConfigError("--precision fp16 runs on a GPU (--device cuda); on the CPU use bf16")
        return TorchDense(model, precision)
    if precision != "fp32":
        raise ConfigError(
            f"--precision {precision} is the torch runtime's: use --runtime torch "
            f"(--runtime {name} runs in float32)"
        )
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
    crop classifier of a two-stage model. The same as :func:`finish_batch` of
    :func:`dense_batch`, the two halves :mod:`signhunter.detect.overlap` runs side by side."""
    if dense is None:
        return model(images)
    return finish_batch(model, dense, images, dense_batch(model, dense, images))


def dense_batch(model, dense, images):
    """The first half of :func:`run_model`: ``(image_list, original sizes, head outputs)``,
    the images prepared and the dense part run by ``dense``."""
    image_list, original = prepare(detector_of(model), images)
    return image_list, original, dense.run(image_list.tensors)


def finish_batch(model, dense, images, dense_out) -> list[dict]:
    """The second half of :func:`run_model`: the dense part's outputs decoded to detections
    in original pixels, then relabelled by a two-stage model's crop classifier."""
    image_list, original, head = dense_out
    outputs = postprocess(detector_of(model), image_list, head, original, dense.name)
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
