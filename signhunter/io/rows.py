"""Typed DataFrames of the ``frames`` and ``annotations`` tables built from reader rows.

Readers collect plain dicts and build each table once through Arrow with the declared schema,
so the dtypes are exactly those of :mod:`signhunter.tables` (object strings, int32, float32).
Extra columns keep what the reader saw: ``heading_source`` in frames (``xml``, ``exif``,
``exif-magnetic``, ``trajectory``, or ``none`` for a box-only frame), ``side_raw`` in annotations
(the ``<side>`` text) and ``ignore`` (a box that is neither a sign to learn nor background: COCO
``iscrowd``, VOC ``difficult``; see :mod:`.boxsets`; null reads as false).
"""

from __future__ import annotations

import pandas as pd
import pyarrow as pa

from signhunter.tables import ANNOTATIONS, FRAMES, Column, TableSchema, to_pandas

# ``time``: the frame's time in seconds where the input has one (a frames table, a video's
# frames), null otherwise; detect carries it into the detections (condense's first/last seen)
FRAMES_READ = FRAMES.extend(
    "frames",
    Column("heading_source", pa.string()),
    Column("time", pa.float64(), True, nullable=True),
)
ANNOTATIONS_READ = ANNOTATIONS.extend(
    "annotations", Column("side_raw", pa.string()), Column("ignore", pa.bool_())
)


def _arrow_schema(schema: TableSchema) -> pa.Schema:
    return pa.schema([pa.field(c.name, c.type) for c in schema.columns])


def build(rows: list[dict], schema: TableSchema) -> pd.DataFrame:
    """A DataFrame with exactly the columns of ``schema`` (missing keys are nulls)."""
    table = pa.Table.from_pylist(rows, schema=_arrow_schema(schema))
    return to_pandas(table)


def frames_frame(rows: list[dict]) -> pd.DataFrame:
    return build(rows, FRAMES_READ)


def annotations_frame(rows: list[dict]) -> pd.DataFrame:
    return build(rows, ANNOTATIONS_READ)


def concat(frames: list[pd.DataFrame], schema: TableSchema) -> pd.DataFrame:
    """Concatenate per-segment tables, keeping the declared dtypes even when all are empty."""
    parts = [f for f in frames if len(f)]
    if not parts:
        return build([], schema)
    if len(parts) == 1:
        return parts[0].reset_index(drop=True)
    return pd.concat(parts, ignore_index=True)
