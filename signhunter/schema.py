"""The declared schema of every table signhunter reads or writes, one :class:`TableSchema` each.

The stages' tables (frames, annotations, detections, tracks, signs, matches: docs/formats.md)
and the truth of a synthetic world (docs/synth.md). :mod:`signhunter.tables` checks, reads and
writes them.
"""

from __future__ import annotations

from dataclasses import dataclass

import pyarrow as pa

from signhunter.errors import unknown_name


@dataclass(frozen=True)
class Column:
    """One declared column. ``finite``: no NaN or infinity allowed (and no nulls, unless
    ``nullable``: then a value is finite or missing, e.g. the position of a box-only frame).
    ``bounds``: the closed range every (non-null) value must lie in."""

    name: str
    type: pa.DataType
    finite: bool = False
    nullable: bool = False
    bounds: tuple[float, float] | None = None


@dataclass(frozen=True)
class TableSchema:
    """A named table: its declared columns, in order. Extra columns are allowed."""

    name: str
    columns: tuple[Column, ...]

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.columns]

    def column(self, name: str) -> Column:
        for c in self.columns:
            if c.name == name:
                return c
        raise KeyError(name)

    def extend(self, name: str, *columns: Column) -> TableSchema:
        return TableSchema(name, self.columns + columns)


# a position column is named lat / lon or *_lat / *_lon: degrees (WGS 84), in range
LATITUDE, LONGITUDE = (-90.0, 90.0), (-180.0, 180.0)


def _c(name: str, type_: pa.DataType, finite: bool = False, nullable: bool = False) -> Column:
    leaf = name.rsplit("_", 1)[-1]
    bounds = LATITUDE if leaf == "lat" else LONGITUDE if leaf == "lon" else None
    return Column(name, type_, finite, nullable, bounds)


_STR, _I32, _I64, _F32, _F64, _BOOL = (
    pa.string(),
    pa.int32(),
    pa.int64(),
    pa.float32(),
    pa.float64(),
    pa.bool_(),
)


def _lat_lon(prefix: str = "", finite: bool = True, nullable: bool = False) -> tuple[Column, ...]:
    """A position's two float64 columns: ``lat``, ``lon`` (or ``PREFIX_lat``, ``PREFIX_lon``)."""
    return tuple(_c(f"{prefix}{leaf}", _F64, finite, nullable) for leaf in ("lat", "lon"))


def _box(type_: pa.DataType = _F32) -> tuple[Column, ...]:
    """A box's four finite columns: ``x1, y1, x2, y2`` (0-based pixel edges)."""
    return tuple(_c(n, type_, True) for n in ("x1", "y1", "x2", "y2"))


_FRAME_COLS = (
    _c("segment", _STR),
    _c("image", _STR),
    _c("frame", _I32),
    # null for a box-only frame (a photograph without GPS: COCO, YOLO, VOC, GTSDB sets)
    *_lat_lon("camera_", nullable=True),
    _c("camera_heading", _F32, True, True),
)

FRAMES = TableSchema("frames", _FRAME_COLS + (_c("width", _I32), _c("height", _I32)))

ANNOTATIONS = TableSchema(
    "annotations",
    FRAMES.columns
    + (_c("sign_id", _STR), _c("label", _STR))
    + _box()
    + (
        *_lat_lon(nullable=True),
        _c("side", _STR),
        _c("assembly", _BOOL),
    ),
)

DETECTIONS = TableSchema(
    "detections",
    (_c("detection_id", _I64),)
    + _FRAME_COLS
    + _box()
    + (
        _c("label", _STR),
        _c("score", _F32, True),
        # null from `detect --boxes-only` (no camera pose): such a table cannot be tracked
        _c("forward_m", _F32, True, True),
        _c("left_m", _F32, True, True),
        *_lat_lon(nullable=True),
    ),
)

TRACKS = DETECTIONS.extend("tracks", _c("track_id", _I64))

SIGNS = TableSchema(
    "signs",
    (
        _c("sign_id", _I64),
        _c("segment", _STR),
        _c("label", _STR),
        *_lat_lon(),
        _c("score", _F32, True),
        _c("n_detections", _I32),
        _c("first_frame", _I32),
        _c("last_frame", _I32),
        _c("method", _STR),
    ),
)

# evaluate's matches: one row per predicted sign and per truth sign, with its partner if any.
# pred_* columns are null for a false negative, truth_* for a false positive.
MATCHES = TableSchema(
    "matches",
    (
        _c("segment", _STR),
        _c("outcome", _STR),  # TP, FP or FN
        _c("pred_sign_id", _I64),
        _c("pred_label", _STR),
        *_lat_lon("pred_", finite=False),
        _c("truth_sign_id", _STR),
        _c("truth_label", _STR),
        *_lat_lon("truth_", finite=False),
        _c("distance_m", _F64),
    ),
)

# `changes`: two surveys of the same roads paired sign by sign (signhunter.changes, one row per
# old sign and per new sign left unpaired, one per pair); old_* null for an added sign, new_*
# for a removed one, distance_m and d2 null for both
CHANGES = TableSchema(
    "changes",
    (
        _c("segment", _STR),  # the road: the segment name without a leading year folder
        _c("change", _STR),  # unchanged, moved, replaced, added, removed; unsurveyed, unconfirmed
        _c("old_sign_id", _I64),
        _c("new_sign_id", _I64),
        _c("old_label", _STR),
        _c("new_label", _STR),
        *_lat_lon("old_", nullable=True),
        *_lat_lon("new_", nullable=True),
        *_lat_lon(),  # where to map it: new, the fused one if unchanged, the old if removed
        _c("distance_m", _F64, True, True),
        _c("d2", _F64, True, True),  # squared Mahalanobis distance of the two positions
    ),
)

# The truth of a synthetic world (``synth``: OUT/truth/*.parquet, docs/synth.md): the columns
# every reader relies on are declared; the many others are kept as written (extra columns).
TRUTH_SIGNS = TableSchema(
    "truth_signs",
    (
        _c("sign_id", _STR),
        _c("segment", _STR),
        _c("year", _I64),
        _c("label", _STR),
        *_lat_lon(),
        _c("side", _STR),
        _c("post_id", _I64),
        _c("present", _BOOL),
        _c("annotated", _BOOL),
    ),
)
TRUTH_POSES = TableSchema(
    "truth_poses",
    (
        _c("segment", _STR),
        _c("year", _I32),
        _c("frame", _I32),
        _c("image", _STR),
        *_lat_lon("true_"),
        _c("true_heading", _F64, True),
        *_lat_lon("camera_"),
        _c("camera_heading", _F64, True),
    ),
)
TRUTH_VIEWS = TableSchema(
    "truth_views",
    (
        _c("segment", _STR),
        _c("year", _I64),
        _c("frame", _I64),
        _c("sign_id", _STR),
        _c("label", _STR),
        _c("distance_m", _F64),
        _c("annotated", _BOOL),
    ),
)
TRUTH_ANNOTATIONS = TableSchema(
    "truth_annotations",
    (
        _c("segment", _STR),
        _c("image", _STR),
        _c("frame", _I64),
        _c("year", _I64),
        _c("sign_id", _STR),
        _c("label", _STR),
        *_box(_F64),
        *_lat_lon(nullable=True),
        _c("distance_m", _F64),
    ),
)

SCHEMAS: dict[str, TableSchema] = {
    s.name: s
    for s in (
        FRAMES,
        ANNOTATIONS,
        DETECTIONS,
        TRACKS,
        SIGNS,
        MATCHES,
        CHANGES,
        TRUTH_SIGNS,
        TRUTH_POSES,
        TRUTH_VIEWS,
        TRUTH_ANNOTATIONS,
    )
}


def get_schema(kind: str | TableSchema) -> TableSchema:
    if isinstance(kind, TableSchema):
        return kind
    try:
        return SCHEMAS[kind]
    except KeyError:
        raise unknown_name("table", kind, SCHEMAS) from None
