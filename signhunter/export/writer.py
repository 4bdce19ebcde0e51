"""Export a ``signs`` table to a GIS format chosen by the file's suffix; writes are atomic."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pandas as pd

from signhunter.errors import InputError, OutputError, output_error, unknown_name
from signhunter.tables import atomic_write_text, check_output

FORMATS = {
    ".geojson": "GeoJSON",
    ".csv": "CSV",
    ".gpkg": "GPKG",
    ".kml": "KML",
}


def export_format(path: str | Path) -> str:
    """The format name for ``path``'s suffix; an unknown one raises 'expected one of ...'."""
    suffix = Path(path).suffix.lower()
    try:
        return FORMATS[suffix]
    except KeyError:
        raise unknown_name("export format", suffix or str(path), FORMATS) from None


def export_signs(signs: pd.DataFrame, path: str | Path) -> str:
    """Write ``signs`` (needs ``lat``, ``lon``) to ``path`` in the format of its suffix.

    GeoJSON and CSV are written by signhunter; GeoPackage and KML by GDAL through pyogrio, to a
    temporary file beside ``path`` that is renamed over it. Returns the format name.
    """
    path = Path(path)
    fmt = export_format(path)
    missing = [c for c in ("lat", "lon") if c not in signs.columns]
    if missing:
        raise InputError(f"cannot export without column(s) {', '.join(missing)}", path)
    check_output(path)  # a folder given as the file, a missing or unwritable folder
    if fmt == "GeoJSON":
        from signhunter.export.geojson import geojson_text

        atomic_write_text(path, geojson_text(signs))
    elif fmt == "CSV":
        from signhunter.export.csvfile import csv_text

        atomic_write_text(path, csv_text(signs))
    else:
        from signhunter.export.ogr import write_ogr

        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
        os.unlink(tmp)  # GDAL creates the file itself (an empty one is not a GeoPackage)
        try:
            write_ogr(signs, Path(tmp), fmt)
            os.replace(tmp, path)
        except BaseException as err:
            for leftover in Path(tmp).parent.glob(Path(tmp).name + "*"):
                leftover.unlink(missing_ok=True)
            if isinstance(err, OSError):
                raise output_error(err, path) from None
            if isinstance(err, Exception) and type(err).__module__.startswith("pyogrio"):
                # GDAL's message on a full disk is kilobytes of SQL: its first line says it
                first = (str(err).strip().splitlines() or [type(err).__name__])[0][:200]
                raise OutputError(f"GDAL could not write the {fmt} file ({first})", path) from None
            raise
    return fmt
