"""Model folders: a safetensors state dict beside a JSON file of the configuration.

Shared by every model of signhunter (detector, similarity network). A folder holds
``model.safetensors`` (tensors only: safetensors cannot carry code, so loading a folder a user
hands over can never run anything; nothing is ever unpickled) and ``config.json``::

    {"kind": "similarity", "format_version": 1, "config": {...}, "extra": {...}}

Every problem with a folder (missing, incomplete, corrupt, another kind, another format version)
raises :class:`~signhunter.errors.ModelError` with one line naming the path.
"""

from __future__ import annotations

import json
from pathlib import Path

from signhunter import __version__
from signhunter.errors import ModelError
from signhunter.tables import atomic_write, atomic_write_text

WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.json"


def save_model(
    directory: str | Path,
    state_dict: dict,
    config: dict,
    kind: str,
    version: int,
    extra: dict | None = None,
) -> Path:
    """Write ``state_dict`` (name -> tensor) and ``config`` into ``directory`` (created if needed).

    Each file is written atomically; the weights first, so a folder whose config.json is there
    has its weights. ``extra``: free JSON (training command, metrics) kept beside the config.
    """
    from safetensors.torch import save as st_save

    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ModelError(f"cannot create the model folder ({err.strerror})", directory) from None
    tensors = {k: v.detach().cpu().contiguous() for k, v in state_dict.items()}
    blob = st_save(tensors, metadata={"kind": kind, "format_version": str(version)})
    atomic_write(directory / WEIGHTS_FILE, lambda f: f.write(blob))
    doc = {"kind": kind, "format_version": version, "config": config, "extra": extra or {}}
    atomic_write_text(directory / CONFIG_FILE, json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return directory


def read_config(directory: str | Path, expected_kind: str, version: int) -> dict:
    """The checked ``config.json`` of a model folder (kind, format_version, config, extra)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ModelError(f"not a model folder (expected a folder with {CONFIG_FILE})", directory)
    path = directory / CONFIG_FILE
    if not path.is_file():
        raise ModelError(f"missing {CONFIG_FILE}: not a signhunter model folder", directory)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ModelError(f"unreadable JSON ({str(err).splitlines()[0]})", path) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("config"), dict):
        raise ModelError("not a signhunter model config (no 'config' object)", path)
    kind = doc.get("kind")
    if kind != expected_kind:  # a detector's folder names its format, not a kind
        found = kind if kind is not None else doc.get("format")
        what = f"a {found!r} model" if found else "a model of no known kind"
        raise ModelError(f"holds {what}, expected a {expected_kind!r} model", directory)
    found = doc.get("format_version")
    if found != version:
        raise ModelError(
            f"model format version {found!r}, this signhunter reads version {version}", directory
        )
    doc.setdefault("extra", {})
    return doc


def load_state(directory: str | Path, expected_kind: str, version: int) -> tuple[dict, dict]:
    """``(state_dict, config_document)`` of a model folder, checked; tensors on the CPU."""
    from safetensors import SafetensorError
    from safetensors.torch import load as st_load

    doc = read_config(directory, expected_kind, version)
    path = Path(directory) / WEIGHTS_FILE
    if not path.is_file():
        raise ModelError(f"missing {WEIGHTS_FILE}", directory)
    try:
        state = st_load(path.read_bytes())
    except (SafetensorError, OSError, ValueError) as err:
        raise ModelError(f"corrupt weights ({str(err).splitlines()[0]})", path) from None
    return state, doc


def load_into(module, state: dict, directory: str | Path) -> None:
    """``module.load_state_dict(state)`` with a mismatch reported as a ModelError."""
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as err:
        first = str(err).splitlines()[0]
        raise ModelError(
            f"weights do not fit the configured network ({first})", directory
        ) from None


def check_format(doc, fmt: str, version: int, source, kind: str, label: str) -> dict:
    """``doc`` (a parsed JSON document) when it is a dict of ``format`` ``fmt`` at
    ``format_version`` ``version``; else a one-line ModelError naming ``source``.

    Shared by the JSON files that carry a ``format`` key (the detector's and the classifier's
    configs, ``range.json``, the sign-confidence model). ``kind`` names the file's model in the
    format error ("not a signhunter detector"), ``label`` in the version error ("model format
    version 2").
    """
    if not isinstance(doc, dict) or doc.get("format") != fmt:
        raise ModelError(f"not a signhunter {kind} (format is not {fmt!r})", source)
    found = doc.get("format_version")
    if found != version:
        raise ModelError(
            f"{label} format version {found!r}; this signhunter ({__version__}) reads "
            f"version {version}",
            source,
        )
    return doc
