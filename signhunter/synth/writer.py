"""Writing a synthetic survey in the ARTS v2 layout, plus the truth beside it.

``OUT/<segment>/Annotations/<frame>.xml`` and ``OUT/<segment>/JPEGImages/<frame>.jpg``, written
through :func:`signhunter.io.arts_xml.annotation_xml` so the ARTS reader reads them back with no
special case. A segment is written into a hidden temporary folder and renamed into place when
complete, so an interrupted run never leaves a half segment that a reader would trust.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from signhunter.errors import InputError, output_error
from signhunter.tables import atomic_write_text


class SegmentWriter:
    """Collects one segment's files in ``<parent>/.<name>.partial`` and renames it on commit."""

    def __init__(self, final: Path):
        self.final = Path(final)
        self.tmp = self.final.parent / f".{self.final.name}.partial"
        try:
            self.final.parent.mkdir(parents=True, exist_ok=True)
            if self.tmp.exists():
                shutil.rmtree(self.tmp)
            (self.tmp / "Annotations").mkdir(parents=True)
            (self.tmp / "JPEGImages").mkdir()
        except OSError as err:  # a read-only folder: one line, as every output
            raise output_error(err, self.tmp) from None

    def write_frame(self, stem: str, jpeg: bytes, xml: bytes) -> str:
        image = self.tmp / "JPEGImages" / f"{stem}.jpg"
        try:
            image.write_bytes(jpeg)
            (self.tmp / "Annotations" / f"{stem}.xml").write_bytes(xml)
        except OSError as err:  # a disk that fills: the partial folder is removed by abort
            raise output_error(err, image) from None
        return f"JPEGImages/{stem}.jpg"

    def commit(self) -> None:
        try:
            if self.final.exists():
                shutil.rmtree(self.final)
            os.replace(self.tmp, self.final)
        except OSError as err:
            raise output_error(err, self.final) from None

    def abort(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)


def prepare_out(out: Path, overwrite: bool) -> None:
    """Refuse to write into a non-empty folder unless ``overwrite``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", out)
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise InputError("folder is not empty; choose a new one or pass --overwrite", out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise output_error(err, out) from None


def write_json(path: Path, data: dict) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")
