"""Saving and loading a detector: ``model.safetensors`` plus ``config.json``. Never unpickles.

``config.json`` holds the format version, the :class:`DetectorConfig` (with the class list),
the signhunter version that wrote it, and free provenance (the exact training command, the
figures it reached). :func:`load_model` checks the folder, the files and the version and raises
:class:`ModelError` with one line otherwise; tensors come only from safetensors.

A folder whose detector is class-agnostic (``config.AGNOSTIC``) also holds the crop classifier
that names each box's class (``classifier.safetensors`` + ``classifier.json``,
:mod:`signhunter.detect.classifier`); :func:`load_model` loads it and the detector carries it
(``classifier.attached_classifier(model)``, ``info.classifier``). A folder may also hold the size
prior of the offsets (``range.json``, :mod:`signhunter.detect.ranging`), carried the same way
(``ranging.attached_range_model(model)``, ``info.range_model``). :func:`model_fingerprint` is
the one hash of everything in a folder that decides the detections (the run key, the tables'
``model_sha256``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from signhunter import __version__
from signhunter.detect.config import AGNOSTIC, DetectorConfig
from signhunter.errors import ConfigError, ModelError
from signhunter.modelio import check_format
from signhunter.tables import atomic_write, atomic_write_text

FORMAT = "signhunter-gps-retinanet"
FORMAT_VERSION = 1
WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.json"
_PICKLES = (".pt", ".pth", ".pkl", ".pickle", ".ckpt", ".bin")


@dataclass(frozen=True)
class ModelInfo:
    """What a model folder says about itself."""

    path: str
    config: DetectorConfig
    provenance: dict = field(default_factory=dict)
    signhunter_version: str = ""
    classifier: object | None = None  # classifier.ClassifierInfo of an agnostic detector's folder
    range_model: object | None = None  # ranging.RangeModel when the folder holds range.json


def default_model_dir() -> Path:
    """Where the shipped default detector lives inside the package."""
    from signhunter.weights import shipped

    return shipped("detector")


def save_model(
    model, out_dir: str | Path, provenance: dict | None = None, half: bool = False
) -> Path:
    """Write ``model`` (a GPSRetinaNet) to ``out_dir``: weights first, then the JSON, atomically.

    ``half`` stores floating tensors as float16 (half the size: the shipped default must stay
    small); they are loaded back into float32 parameters.
    """
    import torch

    state = {}
    for k, v in model.state_dict().items():
        v = v.detach().cpu()
        if half and v.is_floating_point():
            v = v.to(torch.float16)
        state[k] = v.contiguous()
    return write_model_files(
        out_dir, state, WEIGHTS_FILE, CONFIG_FILE, FORMAT, FORMAT_VERSION, model.config, provenance
    )


def write_model_files(
    out_dir, state: dict, weights_name, config_name, fmt, version, config, provenance
) -> Path:
    """The writing half of :func:`read_config_doc`, shared by the detector and the classifier:
    ``state`` as safetensors (``weights_name``) first, then the JSON (``config_name``: format,
    version, signhunter version, ``config.to_dict()``, provenance), both atomic."""
    from safetensors.torch import save

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = save(state, metadata={"format": fmt, "format_version": str(version)})
    atomic_write(out / weights_name, lambda f: f.write(data))
    doc = {
        "format": fmt,
        "format_version": version,
        "signhunter_version": __version__,
        "config": config.to_dict(),
        "provenance": provenance or {},
    }
    atomic_write_text(out / config_name, json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return out


def read_info(model_dir: str | Path) -> ModelInfo:
    """Check a model folder's files and read its ``config.json`` (no tensors loaded)."""
    path = Path(model_dir)
    if not path.exists():
        raise ModelError("no such model folder", path)
    if not path.is_dir():
        if path.suffix in _PICKLES:
            raise ModelError(_pickle_message(), path)
        raise ModelError(f"not a model folder (expected {WEIGHTS_FILE} and {CONFIG_FILE})", path)
    weights = path / WEIGHTS_FILE
    if not weights.is_file():
        pickles = sorted(p.name for p in path.iterdir() if p.suffix in _PICKLES)
        if pickles:
            raise ModelError(f"{pickles[0]}: {_pickle_message()}", path)
        raise ModelError(f"missing {WEIGHTS_FILE}", path)
    config, doc = read_config_doc(path, CONFIG_FILE, FORMAT, FORMAT_VERSION, DetectorConfig)
    return ModelInfo(
        str(path), config, doc.get("provenance") or {}, doc.get("signhunter_version", "")
    )


def read_config_doc(folder: Path, name: str, fmt: str, version: int, config_cls, what=""):
    """``(config, doc)`` from the JSON file ``name`` of a model folder, checked: it parses, has
    format ``fmt`` at ``version``, and its ``config`` builds ``config_cls`` with a class list.

    Shared by the detector's ``config.json`` and the classifier's ``classifier.json``; ``what``
    ("" or "classifier ") names the part in the one-line errors.
    """
    path = Path(folder) / name
    if not path.is_file():
        raise ModelError(f"missing {name}", folder)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ModelError(f"not valid JSON ({str(err).splitlines()[0]})", path) from None
    kind = "crop classifier" if what else "detector"
    check_format(doc, fmt, version, path, kind, what.strip() or "model")
    try:
        config = config_cls.from_dict(doc.get("config") or {})
    except (ConfigError, TypeError) as err:
        raise ModelError(f"{what}configuration of another version: {err}", path) from None
    if not config.classes:
        raise ModelError(f"the {what}configuration has no class list", path)
    return config, doc


def _pickle_message() -> str:
    return (
        f"a pickle file; signhunter loads only safetensors weights ({WEIGHTS_FILE}), never pickles"
    )


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def model_fingerprint(model_dir: str | Path | None = None) -> str:
    """The model's identity for run keys and table metadata: the sha256 of ``model.safetensors``
    alone for a detector that names its own classes and has no ``range.json``; otherwise the
    sha256 of that hash and the hashes of ``classifier.safetensors`` and ``classifier.json`` (a
    class-agnostic detector's: its crop size and context change the labels too) and of
    ``range.json`` (it changes the offsets)."""
    from signhunter.detect import classifier as clf
    from signhunter.detect.ranging import RANGE_FILE

    path = Path(model_dir) if model_dir is not None else default_model_dir()
    weights = _sha256(path / WEIGHTS_FILE)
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
        h.update(f"{name}:{_sha256(f) if f.is_file() else 'missing'}".encode())
    return h.hexdigest()


def load_model(
    model_dir: str | Path | None = None, device: str = "cpu", with_classifier: bool = True
):
    """``(model, info)`` from a model folder (default: the shipped one), in eval mode.

    A class-agnostic detector comes with its crop classifier (carried by the model, see
    :func:`signhunter.detect.classifier.attached_classifier`; its info in ``info.classifier``);
    without one it is a ModelError. ``with_classifier=False`` loads the detector alone (training
    checkpoints).
    """
    import torch
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    from signhunter.detect.model import GPSRetinaNet

    path = Path(model_dir) if model_dir is not None else default_model_dir()
    if model_dir is None and not (path / WEIGHTS_FILE).is_file():
        raise ModelError(
            "no shipped default detector in this installation; train one with "
            "`signhunter train detector` and pass --model",
            path,
        )
    info = read_info(path)
    try:
        state = load_file(str(path / WEIGHTS_FILE), device="cpu")
    except (SafetensorError, OSError, ValueError) as err:
        raise ModelError(
            f"not a safetensors file ({str(err).splitlines()[0]})", path / WEIGHTS_FILE
        ) from None
    model = GPSRetinaNet(info.config)
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    bad = [k for k in own if k in state and tuple(state[k].shape) != tuple(own[k].shape)]
    if missing or unexpected or bad:
        what = (
            missing[:1]
            and f"missing {missing[0]}"
            or unexpected[:1]
            and f"unexpected {unexpected[0]}"
            or f"shape of {bad[0]}"
        )
        raise ModelError(
            f"weights do not fit the configuration ({len(missing)} missing, {len(unexpected)} "
            f"unexpected, {len(bad)} of another shape; first: {what})",
            path / WEIGHTS_FILE,
        )
    model.load_state_dict(state)
    model.eval()
    if with_classifier and tuple(info.config.classes) == AGNOSTIC:
        from dataclasses import replace

        from signhunter.detect import classifier as clf

        if not clf.has_classifier(path):
            raise ModelError(
                f"a class-agnostic detector without its crop classifier ({clf.WEIGHTS_FILE}, "
                f"{clf.CONFIG_FILE}): train it with signhunter train classifier DATA --out {path}",
                path,
            )
        classifier, cinfo = clf.load_classifier(path, device=device)
        clf.attach_classifier(model, classifier)
        info = replace(info, classifier=cinfo)
    from signhunter.detect import ranging

    if (path / ranging.RANGE_FILE).is_file():
        from dataclasses import replace

        rm = ranging.read_range_model(path)
        ranging.attach_range_model(model, rm)
        info = replace(info, range_model=rm)
    return model.to(torch.device(device)), info
