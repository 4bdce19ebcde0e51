"""The shipped models, package data: ``detector/``, ``similarity/``, ``condense/``.

:func:`shipped` is the one place that knows where they are (docs/models.md says how each was
made).
"""

from __future__ import annotations

from pathlib import Path


def shipped(name: str) -> Path:
    """The shipped model folder (or file) ``name`` inside the package: ``detector``,
    ``similarity`` or ``condense/confidence.json``."""
    return Path(__file__).resolve().parent / name
