"""Frames tables: a CSV or Parquet list of images with their camera pose, one row a frame.

Columns (names in any case): ``image`` (the path relative to the table's folder), ``lat``,
``lon`` (WGS84 degrees), ``heading`` (degrees clockwise from true north) and optionally
``time`` (ISO-8601, or seconds). Other columns are ignored. Tools that export frame lists
write such a table; ``signhunter frames`` writes one (``frames.parquet``) beside the frames it
samples from a video.

A frames-table segment is the table file given as a path (``*.csv``, ``*.parquet``), or a
folder holding ``frames.parquet`` or ``frames.csv`` (the Parquet one when both are there). Its
root (the folder image paths are relative to) is the table's folder.

Frames are ordered by ``time`` when every row has a readable one, else by the table's order;
``frame`` is the index in that order over every row, so a bad row leaves a gap. A bad row (a
missing value, a position out of range, a non-finite heading, a missing or corrupt image) is a
:class:`~signhunter.io.problems.Problem` naming the file and the row (1: the first row after
the header), never silently dropped. A table without a required column raises InputError.
"""

from __future__ import annotations

import math
import os
from datetime import datetime, timezone
from pathlib import Path

from signhunter.errors import InputError
from signhunter.io.boxsets import finish
from signhunter.io.images import image_size
from signhunter.io.problems import SKIPS_FRAME, SKIPS_NOTHING, Problem
from signhunter.io.trajectory import normalise_heading

TABLE_NAMES = ("frames.parquet", "frames.csv")  # a folder's table, in this order
TABLE_SUFFIXES = (".csv", ".parquet")
REQUIRED = ("image", "lat", "lon", "heading")
OPTIONAL = ("time",)
HEADING_SOURCE = "table"


TABLE_KIND = "frames table"  # the ``table`` of its signhunter metadata, as written here


def table_file(folder: Path) -> Path | None:
    """The frames table of a folder (``frames.parquet``, else ``frames.csv``), or None. A
    Parquet file signhunter wrote as another table (``inspect --frames frames.parquet`` writes
    the ``frames`` table) is not one."""
    for name in TABLE_NAMES:
        if (folder / name).is_file() and not _other_table(folder / name):
            return folder / name
    return None


def _other_table(path: Path) -> bool:
    if path.suffix.lower() != ".parquet":
        return False
    import pyarrow.parquet as pq

    from signhunter.tables import read_metadata_from_schema

    try:
        kind = read_metadata_from_schema(pq.read_schema(path)).get("table")
    except (OSError, ValueError):
        return False  # unreadable: the reader names it
    return isinstance(kind, str) and kind != TABLE_KIND


def is_table_file(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in TABLE_SUFFIXES


def _load(table: Path) -> tuple[list[tuple[int, dict]], dict]:
    """``([(row number, row keyed by lower-case column)], signhunter metadata)``; a CSV's
    blank lines are no rows, but keep their numbers."""
    if table.suffix.lower() == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        from signhunter.tables import read_metadata_from_schema

        try:
            data = pq.read_table(table)
        except (pa.ArrowInvalid, OSError) as err:
            raise InputError(
                f"not a readable Parquet file ({str(err).splitlines()[0]})", table
            ) from None
        columns = list(data.column_names)
        rows = list(enumerate(data.to_pylist(), 1))
        meta = read_metadata_from_schema(data.schema)
    else:
        import csv

        try:
            with open(table, newline="", encoding="utf-8-sig") as f:
                reader = csv.reader(f)
                columns = next(reader, [])
                body = list(reader)
        except (OSError, UnicodeDecodeError, csv.Error) as err:
            raise InputError(f"not a readable CSV file ({err})", table) from None
        columns = [c.strip() for c in columns]
        rows = [
            (n, dict(zip(columns, r, strict=False)))
            for n, r in enumerate(body, 1)
            if any(v.strip() for v in r)
        ]
        meta = {}
    lower = {c.lower(): c for c in reversed(columns)}  # the first of equal names wins
    missing = [c for c in REQUIRED if c not in lower]
    if missing:
        found = ", ".join(columns) if columns else "none"
        raise InputError(
            f"frames table without column(s) {', '.join(missing)}: expected "
            f"{', '.join(REQUIRED)}[, time], found {found}",
            table,
        )
    keys = {k: lower[k] for k in (*REQUIRED, *OPTIONAL) if k in lower}
    return [(n, {k: r.get(c) for k, c in keys.items()}) for n, r in rows], meta


def _blank(value) -> bool:
    if value is None:
        return True
    if isinstance(value, float) and math.isnan(value):
        return False  # a NaN is a value, and a bad one: named as such
    return isinstance(value, str) and not value.strip()


def _number(value) -> float:
    if isinstance(value, bool):
        raise ValueError("a boolean")
    return float(value.strip() if isinstance(value, str) else value)


def parse_time(value) -> float:
    """Seconds from a time value: a number (seconds), an ISO-8601 text (Unix seconds, UTC
    when no zone is given) or a datetime. Raises ValueError."""
    if isinstance(value, datetime):
        when = value
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        t = float(value)
        if not math.isfinite(t):
            raise ValueError("not finite")
        return t
    else:
        text = str(value).strip()
        try:
            t = float(text)
        except ValueError:
            when = datetime.fromisoformat(text[:-1] + "+00:00" if text.endswith("Z") else text)
        else:
            if not math.isfinite(t):
                raise ValueError("not finite")
            return t
    if when.tzinfo is None:
        when = when.replace(tzinfo=timezone.utc)
    return when.timestamp()


def _row(
    i: int, raw: dict, time: float | None, table: Path, root: Path, problems: list[Problem]
) -> dict | None:
    """One checked row (``image``, pose, ``time``: the row's, read by :func:`_raw_time`), or
    None with the problem that drops it."""
    where = f"row {i}"
    for key in REQUIRED:
        if _blank(raw.get(key)):
            problems.append(
                Problem(str(table), f"{where}: no {key}; frame skipped", "bad-row", SKIPS_FRAME)
            )
            return None
    values = {}
    for key in ("lat", "lon", "heading"):
        try:
            values[key] = _number(raw[key])
        except (TypeError, ValueError):
            problems.append(
                Problem(
                    str(table),
                    f"{where}: {key} {raw[key]!r} is not a number; frame skipped",
                    "bad-coordinate",
                    SKIPS_FRAME,
                )
            )
            return None
    lat, lon, heading = values["lat"], values["lon"], values["heading"]
    why = None
    if not (math.isfinite(lat) and math.isfinite(lon)):
        why = f"position {lat}, {lon} is not finite"
    elif abs(lat) > 90.0 or abs(lon) > 180.0:
        why = f"position {lat}, {lon} out of range (|lat| <= 90, |lon| <= 180)"
    elif lat == 0.0 and lon == 0.0:
        why = "position 0, 0 (no GPS fix)"
    elif not math.isfinite(heading) or abs(heading) > 360.0:
        why = f"heading {heading} is not a heading in [-360, 360]"
    if why is not None:
        problems.append(
            Problem(str(table), f"{where}: {why}; frame skipped", "bad-coordinate", SKIPS_FRAME)
        )
        return None
    image = str(raw["image"]).strip()
    if os.path.isabs(image):
        image = os.path.relpath(image, root)
    try:
        width, height = image_size(root / image)
    except InputError as err:
        kind = "missing-image" if not (root / image).exists() else "corrupt-image"
        problems.append(
            Problem(
                str(root / image),
                f"{err.message} ({where} of {table.name}); frame skipped",
                kind,
                SKIPS_FRAME,
            )
        )
        return None
    if time is None and not _blank(raw.get("time")):
        problems.append(
            Problem(
                str(table),
                f"{where}: time {raw['time']!r} is neither ISO-8601 nor seconds; "
                "the table's order is used",
                "bad-row",
                SKIPS_NOTHING,
            )
        )
    return {
        "image": image,
        "camera_lat": lat,
        "camera_lon": lon,
        "camera_heading": normalise_heading(heading),
        "width": width,
        "height": height,
        "_time": time,
    }


def _raw_time(raw) -> float | None:
    """A row's ``time`` in seconds, None where it is blank or cannot be read."""
    if "time" not in raw or _blank(raw.get("time")):
        return None
    try:
        return parse_time(raw["time"])
    except (TypeError, ValueError, OverflowError):
        return None


def read_frames_table_segment(path: str | Path, name: str, verify_images: bool = False):
    """``(frames, annotations, problems)`` of a frames table (the file, or a folder holding
    ``frames.parquet`` / ``frames.csv``); ``annotations`` is empty. Raises InputError for a
    table that cannot be read or lacks a required column."""
    path = Path(path)
    table = path if path.is_file() else table_file(path)
    if table is None:
        raise InputError(f"no {' or '.join(TABLE_NAMES)} in this folder", path)
    root = table.parent
    raws, meta = _load(table)
    problems: list[Problem] = []
    times = [_raw_time(raw) for _, raw in raws]
    order = range(len(raws))
    if raws and all(t is not None for t in times):  # every row timed: frames in time order,
        order = sorted(order, key=lambda i: (times[i], i))  # a skipped row's too
    checked = [_row(*raws[i], times[i], table, root, problems) for i in order]
    rows = []
    for frame, r in enumerate(checked):
        if r is None:
            continue
        r["time"] = r.pop("_time")
        rows.append({"segment": name, "frame": frame, "heading_source": HEADING_SOURCE, **r})
    cut = (meta.get("video") or {}).get("cut") if isinstance(meta.get("video"), dict) else None
    if cut:
        problems.append(Problem(str(meta["video"].get("path", table)), str(cut), "cut-video"))
    return finish(rows, [], root, problems, verify_images)


def _schema():
    import pyarrow as pa

    from signhunter.schema import LATITUDE, LONGITUDE, Column, TableSchema

    f64 = pa.float64()
    return TableSchema(
        TABLE_KIND,
        (
            Column("image", pa.string()),
            Column("lat", f64, True, bounds=LATITUDE),
            Column("lon", f64, True, bounds=LONGITUDE),
            Column("heading", f64, True, bounds=(0.0, 360.0)),
            Column("time", f64, True, nullable=True),
            Column("video", pa.string()),
            Column("video_time_s", f64, True),
        ),
    )


def write_frames_table(rows: list[dict], path: Path, metadata: dict) -> str:
    """Write the ``frames.parquet`` of sampled video frames atomically (columns ``image, lat,
    lon, heading, time, video, video_time_s``); returns where it went."""
    import pandas as pd

    from signhunter.tables import write_table

    schema = _schema()
    df = pd.DataFrame(rows, columns=schema.names)
    return write_table(df, path, schema, metadata=metadata)
