"""The one model-file format of signhunter: a JSON header, and safetensors for any tensors.

Every model (the detector, its crop classifier, the size prior of the offsets, the similarity
network, the sign-confidence model) is written as one JSON document whose header is the same::

    {"format": "signhunter-model", "format_version": 2, "kind": "detector",
     "signhunter_version": "0.1.0", "provenance": {...the exact command, the figures...},
     "config": {...}}           # the kind's own body: "config" and/or "model"

and, for a network, a safetensors file of its tensors beside it. Safetensors cannot carry code
and JSON is parsed, never evaluated, so loading a folder a user hands over can never run anything;
nothing is ever unpickled. :func:`load_weights` is the one check that weights fit a network.

Headers of the first format (one ``format`` name per model, e.g. ``signhunter-gps-retinanet``;
the similarity network's ``kind`` with ``extra``) are still read, so model folders made by an
earlier signhunter keep working; they are written only in this format. Every problem (missing,
not JSON, another kind, another version, weights that do not fit) is a :class:`ModelError` of
one line naming the file.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from signhunter import __version__
from signhunter.errors import ConfigError, ModelError, unknown_name
from signhunter.tables import atomic_write, atomic_write_text

FORMAT = "signhunter-model"
FORMAT_VERSION = 2
# the five models, the inventory's calibrated constants (condense/inventory.py) and the label
# confidence (condense/label_confidence.py)
KINDS = (
    "detector",
    "classifier",
    "range",
    "similarity",
    "confidence",
    "inventory",
    "label-confidence",
)
_HEADER_KEYS = ("format", "format_version", "kind", "signhunter_version", "provenance")
# version 1: one format name per model (the similarity network named its kind instead)
_V1_FORMATS = {
    "signhunter-gps-retinanet": "detector",
    "signhunter-crop-classifier": "classifier",
    "signhunter-range-model": "range",
    "signhunter-sign-confidence": "confidence",
}
_V1_EXTRA_KEYS = ("signhunter", "extra")  # range.json's version key; the similarity's provenance
_PICKLES = (".pt", ".pth", ".pkl", ".pickle", ".ckpt", ".bin")


@dataclass(frozen=True)
class ModelHeader:
    """A model file's header and its kind's ``body`` (``config`` and/or ``model``)."""

    kind: str
    body: dict
    provenance: dict = field(default_factory=dict)
    signhunter_version: str = ""
    source: str = ""

    def __post_init__(self):
        if self.kind not in KINDS:
            raise unknown_name("model kind", self.kind, KINDS)
        if not isinstance(self.body, dict):
            raise TypeError(f"a model body must be a dict, got {type(self.body).__name__}")

    def section(self, key: str) -> dict:
        """``body[key]`` as a dict; a one-line ModelError naming the file when it is not one."""
        value = self.body.get(key)
        if not isinstance(value, dict):
            raise ModelError(f"the {self.kind} model has no {key!r} object", self.source)
        return value


@dataclass(frozen=True)
class NetworkInfo:
    """What a network's model file says, read without its tensors: its folder, the checked
    ``config`` and the file's :class:`ModelHeader` (the provenance, the version that wrote it)."""

    path: str
    config: object
    header: ModelHeader

    @property
    def provenance(self) -> dict:
        return self.header.provenance

    @property
    def signhunter_version(self) -> str:
        return self.header.signhunter_version

    @classmethod
    def read(cls, folder: str | Path, file_name: str, kind: str, config_cls):
        """The info of the model file ``folder / file_name`` (checked by :func:`read_config`)."""
        config, header = read_config(Path(folder) / file_name, kind, config_cls)
        return cls(str(folder), config, header)


def header_doc(kind: str, body: dict, provenance: dict | None = None) -> dict:
    """The JSON document of a model: the header, then ``body``'s keys."""
    if kind not in KINDS:
        raise unknown_name("model kind", kind, KINDS)
    clash = sorted(set(body) & set(_HEADER_KEYS))
    if clash:
        raise ValueError(f"a model body may not use the header's keys ({', '.join(clash)})")
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "signhunter_version": __version__,
        "provenance": provenance or {},
        **body,
    }


def parse_header(doc, kind: str, source) -> ModelHeader:
    """The checked header of a parsed document: of this format (or the first) and ``kind``."""
    source = str(source)
    if not isinstance(doc, dict):
        raise ModelError(f"not a signhunter {kind} model (expected a JSON object)", source)
    fmt, version = doc.get("format"), doc.get("format_version")
    if fmt == FORMAT:
        found = doc.get("kind")
        if version != FORMAT_VERSION:
            raise ModelError(
                f"model format version {version!r}; this signhunter ({__version__}) reads "
                f"version {FORMAT_VERSION} (and the first format)",
                source,
            )
    elif fmt in _V1_FORMATS or (fmt is None and doc.get("kind") == "similarity"):
        found = _V1_FORMATS.get(fmt, "similarity")
        if version != 1:
            raise ModelError(
                f"model format version {version!r} of {fmt or found!r}; this signhunter "
                f"({__version__}) reads version {FORMAT_VERSION} (and 1 of the first format)",
                source,
            )
    else:
        raise ModelError(f"not a signhunter {kind} model (format is not {FORMAT!r})", source)
    if found != kind:
        raise ModelError(f"holds a {found!r} model, expected a {kind!r} model", source)
    provenance = doc.get("provenance", doc.get("extra")) or {}
    if not isinstance(provenance, dict):
        raise ModelError("the model's provenance is not a JSON object", source)
    body = {k: v for k, v in doc.items() if k not in _HEADER_KEYS + _V1_EXTRA_KEYS}
    written_by = doc.get("signhunter_version", doc.get("signhunter", ""))
    return ModelHeader(found, body, provenance, str(written_by or ""), source)


def read_header(path: str | Path, kind: str) -> ModelHeader:
    """The checked header of the model file ``path``."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"missing {path.name}", path.parent)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ModelError(f"not valid JSON ({str(err).splitlines()[0]})", path) from None
    return parse_header(doc, kind, path)


def read_config(path: str | Path, kind: str, config_cls):
    """``(config, header)`` of a network's model file: the header checked and its ``config``
    built as ``config_cls`` (``from_dict``) with a class list."""
    header = read_header(path, kind)
    try:
        config = config_cls.from_dict(header.section("config"))
    except (ConfigError, TypeError, ValueError) as err:
        raise ModelError(f"{kind} configuration of another version: {err}", header.source) from None
    if not getattr(config, "classes", None):
        raise ModelError(f"the {kind} configuration has no class list", header.source)
    return config, header


def sha256_of(path: Path) -> str:
    """The SHA-256 of a file (a model's weights, an export), read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_header(path: str | Path, kind: str, body: dict, provenance: dict | None = None) -> Path:
    """Write a model's JSON document atomically (its folder is created if needed)."""
    path = Path(path)
    doc = header_doc(kind, body, provenance)
    _make_folder(path.parent)
    atomic_write_text(path, json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return path


def write_weights(path: str | Path, state: dict, kind: str) -> Path:
    """``state`` (name -> tensor) as safetensors, atomically; written before the header, so a
    model whose header is there has its weights."""
    from safetensors.torch import save

    path = Path(path)
    _make_folder(path.parent)
    tensors = {k: v.detach().cpu().contiguous() for k, v in state.items()}
    blob = save(tensors, metadata={"format": FORMAT, "kind": kind})
    atomic_write(path, lambda f: f.write(blob))
    return path


def load_weights(module, path: str | Path, what: str = "weights"):
    """Load the safetensors file ``path`` into ``module`` (in place; returned), after checking
    that its tensors are exactly the module's: the same names and shapes. Floating tensors
    stored at another precision (a float16 shipped file) are cast on loading."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path)
    if not path.is_file():
        raise ModelError(f"missing {path.name}", path.parent)
    try:
        state = load_file(str(path), device="cpu")
    except (SafetensorError, OSError, ValueError) as err:
        raise ModelError(f"not a safetensors file ({str(err).splitlines()[0]})", path) from None
    own = module.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    bad = [k for k in own if k in state and tuple(state[k].shape) != tuple(own[k].shape)]
    if missing or unexpected or bad:
        first = (
            f"missing {missing[0]}"
            if missing
            else f"unexpected {unexpected[0]}"
            if unexpected
            else f"shape of {bad[0]}"
        )
        raise ModelError(
            f"{what} do not fit the configured network ({len(missing)} missing, "
            f"{len(unexpected)} unexpected, {len(bad)} of another shape; first: {first})",
            path,
        )
    module.load_state_dict(state, strict=True)
    return module


def refuse_pickles(folder: Path, weights_name: str) -> None:
    """A ModelError when a model folder has no ``weights_name`` but holds a pickle instead."""
    pickles = sorted(p.name for p in folder.iterdir() if p.suffix in _PICKLES)
    if pickles and not (folder / weights_name).is_file():
        raise ModelError(f"{pickles[0]}: {pickle_message()}", folder)


def pickle_message() -> str:
    return "a pickle file; signhunter loads only safetensors weights, never pickles"


def is_pickle_name(path: Path) -> bool:
    return Path(path).suffix in _PICKLES


def _make_folder(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ModelError(f"cannot create the model folder ({err.strerror})", folder) from None
