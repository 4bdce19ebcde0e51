"""Saving and loading a detector's model folder, in signhunter's one model format
(:mod:`signhunter.modelio`: a JSON header per model, safetensors for tensors, never a pickle).

A folder holds the detector (``model.safetensors`` + ``config.json``, kind ``detector``: its
:class:`DetectorConfig` with the class list and the provenance, the exact training command and
the figures it reached) and, where it has them, the crop classifier that names each box of a
class-agnostic detector (``classifier.safetensors`` + ``classifier.json``,
:mod:`signhunter.detect.classifier`) and the size prior of the offsets (``range.json``,
:mod:`signhunter.detect.ranging`). :func:`load_model` loads them all as one
:class:`~signhunter.detect.sign_detector.SignDetector`. :func:`model_fingerprint` is the one hash
of everything in a folder that decides the detections (the run key, the tables'
``model_sha256``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

from signhunter.detect.config import AGNOSTIC, DetectorConfig
from signhunter.errors import ModelError
from signhunter.modelio import (
    NetworkInfo,
    is_pickle_name,
    load_weights,
    pickle_message,
    refuse_pickles,
    sha256_of,
    write_header,
    write_weights,
)

KIND = "detector"
WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.json"


@dataclass(frozen=True)
class ModelInfo(NetworkInfo):
    """What a model folder says about itself (``config``: its :class:`DetectorConfig`)."""

    classifier: object | None = None  # classifier.ClassifierInfo of an agnostic detector's folder
    range_model: object | None = None  # ranging.RangeModel when the folder holds range.json


def default_model_dir() -> Path:
    """Where the shipped default detector lives inside the package."""
    from signhunter.weights import shipped

    return shipped("detector")


def save_model(
    model, out_dir: str | Path, provenance: dict | None = None, half: bool = False
) -> Path:
    """Write ``model`` (a GPSRetinaNet) to ``out_dir``: weights first, then the header.

    ``half`` stores floating tensors as float16 (half the size: the shipped default must stay
    small); they are loaded back into float32 parameters.
    """
    import torch

    state = {}
    for k, v in model.state_dict().items():
        v = v.detach().cpu()
        state[k] = v.to(torch.float16) if half and v.is_floating_point() else v
    out = Path(out_dir)
    write_weights(out / WEIGHTS_FILE, state, KIND)
    write_header(out / CONFIG_FILE, KIND, {"config": model.config.to_dict()}, provenance)
    return out


def read_info(model_dir: str | Path) -> ModelInfo:
    """Check a model folder's files and read its ``config.json`` (no tensors loaded)."""
    path = Path(model_dir)
    if not path.exists():
        raise ModelError("no such model folder", path)
    if not path.is_dir():
        if is_pickle_name(path):
            raise ModelError(pickle_message(), path)
        raise ModelError(f"not a model folder (expected {WEIGHTS_FILE} and {CONFIG_FILE})", path)
    refuse_pickles(path, WEIGHTS_FILE)
    if not (path / WEIGHTS_FILE).is_file():
        raise ModelError(f"missing {WEIGHTS_FILE}", path)
    return ModelInfo.read(path, CONFIG_FILE, KIND, DetectorConfig)


def model_fingerprint(model_dir: str | Path | None = None) -> str:
    """The model's identity for run keys and table metadata: the sha256 of ``model.safetensors``
    alone for a detector that names its own classes and has no ``range.json``; otherwise the
    sha256 of that hash and the hashes of ``classifier.safetensors`` and ``classifier.json`` (a
    class-agnostic detector's: its crop size and context change the labels too) and of
    ``range.json`` (it changes the offsets)."""
    from signhunter.detect import classifier as clf
    from signhunter.detect.ranging import RANGE_FILE

    path = Path(model_dir) if model_dir is not None else default_model_dir()
    weights = sha256_of(path / WEIGHTS_FILE)
    names = []
    if tuple(read_info(path).config.classes) == AGNOSTIC:
        names += [clf.WEIGHTS_FILE, clf.CONFIG_FILE]
    if (path / RANGE_FILE).is_file():
        names.append(RANGE_FILE)
    if not names:
        return weights
    h = hashlib.sha256(weights.encode())
    for name in names:
        f = path / name
        h.update(f"{name}:{sha256_of(f) if f.is_file() else 'missing'}".encode())
    return h.hexdigest()


def model_info(model_dir: str | Path | None = None) -> ModelInfo:
    """:func:`read_info` of ``model_dir`` (None: the shipped default, with a message saying how
    to train one where an installation has none): the cheap check before any work."""
    path = Path(model_dir) if model_dir is not None else default_model_dir()
    if model_dir is None and not (path / WEIGHTS_FILE).is_file():
        raise ModelError(
            "no shipped default detector in this installation; train one with "
            "`signhunter train detector` and pass --model",
            path,
        )
    return read_info(path)


def load_detector(model_dir: str | Path | None = None):
    """``(GPSRetinaNet in eval mode, ModelInfo)``: the folder's detector alone (training
    checkpoints, and the first part of :func:`load_model`)."""
    from signhunter.detect.model import GPSRetinaNet

    info = model_info(model_dir)
    model = load_weights(GPSRetinaNet(info.config), Path(info.path) / WEIGHTS_FILE, "weights")
    return model.eval(), info


def load_model(model_dir: str | Path | None = None, device: str = "cpu"):
    """``(SignDetector in eval mode, ModelInfo)`` from a model folder (default: the shipped
    one): the detector, and the crop classifier and the size prior where the folder holds them.

    A class-agnostic detector without its crop classifier is a ModelError (load it alone with
    :func:`load_detector`).
    """
    from dataclasses import replace

    import torch

    from signhunter.detect import classifier as clf
    from signhunter.detect import ranging
    from signhunter.detect.sign_detector import SignDetector

    detector, info = load_detector(model_dir)
    path = Path(info.path)
    classifier = range_model = None
    if tuple(info.config.classes) == AGNOSTIC:
        if not clf.has_classifier(path):
            raise ModelError(
                f"a class-agnostic detector without its crop classifier ({clf.WEIGHTS_FILE}, "
                f"{clf.CONFIG_FILE}): train it with signhunter train classifier DATA --out {path}",
                path,
            )
        classifier, cinfo = clf.load_classifier(path)
        info = replace(info, classifier=cinfo)
    if (path / ranging.RANGE_FILE).is_file():
        range_model = ranging.read_range_model(path)
        info = replace(info, range_model=range_model)
    model = SignDetector(detector, classifier, range_model)
    return model.eval().to(torch.device(device)), info
