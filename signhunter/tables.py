"""The tables passed between stages: one declared schema each, checked reads, atomic writes.

Each table of ``docs/formats.md`` is declared once, as a :class:`TableSchema` in
:mod:`signhunter.schema` (re-exported here). Readers check
the declared columns (name, type, finiteness) and fail with one line naming the file, the column,
what was expected and what was found; extra columns are allowed and survive a round trip.
Writers write to a temporary file beside the target and rename it, so an interrupted stage never
leaves a half file that the next stage would trust.

A source or destination of ``"-"`` is standard input or output, so stages chain in a shell
pipeline; progress and summaries go to standard error.
"""

from __future__ import annotations

import io
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from signhunter import __version__
from signhunter.errors import ConfigError, InputError, OutputError, SchemaError, output_error
from signhunter.schema import (  # noqa: F401 (re-exported: readers look here)
    ANNOTATIONS,
    DETECTIONS,
    FRAMES,
    MATCHES,
    SCHEMAS,
    SIGNS,
    TRACKS,
    TRUTH_ANNOTATIONS,
    TRUTH_POSES,
    TRUTH_SIGNS,
    TRUTH_VIEWS,
    Column,
    TableSchema,
    get_schema,
)

STDIO = "-"
METADATA_KEY = b"signhunter"


# --------------------------------------------------------------------------- type checks


def _family(t: pa.DataType) -> str:
    if pa.types.is_string(t) or pa.types.is_large_string(t) or pa.types.is_string_view(t):
        return "string"
    if pa.types.is_dictionary(t):
        return _family(t.value_type)
    if pa.types.is_integer(t):
        return "integer"
    if pa.types.is_floating(t):
        return "float"
    if pa.types.is_boolean(t):
        return "bool"
    return str(t)


def _compatible(found: pa.DataType, expected: pa.DataType) -> bool:
    """Whether a column of type ``found`` can stand for ``expected`` without losing anything.

    Strings of any width, integers of any width (values are range-checked on cast) and floats
    widening to float64 or narrowing to float32 columns (boxes, scores, offsets) are accepted.
    A float32 position is refused: it is already rounded to about a metre.
    """
    if found.equals(expected) or pa.types.is_null(found):
        return True  # a null-typed column (all values missing) takes any declared type
    ff, fe = _family(found), _family(expected)
    if ff != fe:
        return False
    if fe == "float" and expected.equals(pa.float64()):
        return found.bit_width >= 64
    return True


def _describe(t: pa.DataType) -> str:
    return "string" if _family(t) == "string" else str(t)


def conform(table: pa.Table, kind: str | TableSchema, source: str = "<table>") -> pa.Table:
    """Check ``table`` against the schema of ``kind`` and cast the declared columns to it.

    Declared columns come first, in declared order, then the extra columns as they were.
    Raises :class:`SchemaError` naming ``source``, the column, the expected and found type.
    """
    schema = get_schema(kind)
    missing = [n for n in schema.names if n not in table.column_names]
    if missing:
        hint = ""
        other = _written_kind(table.schema)
        if other and other != schema.name:
            hint = f" (this is a {other!r} table; a {schema.name!r} table is expected)"
        raise SchemaError(
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
            f"of the {schema.name!r} table{hint}",
            source,
            found_kind=other if hint else None,
        )
    arrays, fields = [], []
    for col in schema.columns:
        data = table.column(col.name)
        if not _compatible(data.type, col.type):
            raise SchemaError(
                f"column {col.name!r} of the {schema.name!r} table: "
                f"expected {_describe(col.type)}, found {_describe(data.type)}",
                source,
            )
        if not data.type.equals(col.type):
            try:
                data = data.cast(col.type, safe=_family(col.type) != "float")
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as err:
                raise SchemaError(
                    f"column {col.name!r}: cannot convert {_describe(data.type)} to "
                    f"{_describe(col.type)}: {str(err).splitlines()[0]}",
                    source,
                ) from None
        if col.finite and len(data):
            _check_finite(data, col, schema, source)
        if col.bounds is not None and len(data):
            _check_bounds(data, col, schema, source)
        arrays.append(data)
        fields.append(pa.field(col.name, col.type))
    for name in table.column_names:
        if name not in schema.names:
            arrays.append(table.column(name))
            fields.append(table.schema.field(name))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=table.schema.metadata))


def _check_finite(data: pa.ChunkedArray, col: Column, schema: TableSchema, source: str) -> None:
    values = data.to_numpy(zero_copy_only=False)
    bad = ~np.isfinite(values.astype(np.float64, copy=False))
    if col.nullable:
        bad &= ~data.is_null().to_numpy(zero_copy_only=False)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise SchemaError(
            f"column {col.name!r} of the {schema.name!r} table: {int(bad.sum())} value(s) are "
            f"NaN, infinite or missing (first at row {row}: {values[row]!r}); "
            + ("expected finite numbers or nulls" if col.nullable else "expected finite numbers"),
            source,
        )


def _check_bounds(data: pa.ChunkedArray, col: Column, schema: TableSchema, source: str) -> None:
    values = data.to_numpy(zero_copy_only=False).astype(np.float64, copy=False)
    lo, hi = col.bounds
    with np.errstate(invalid="ignore"):
        bad = (values < lo) | (values > hi)  # NaN and null compare false: the finite check's
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise SchemaError(
            f"column {col.name!r} of the {schema.name!r} table: {int(bad.sum())} value(s) "
            f"outside [{lo:g}, {hi:g}] degrees (first at row {row}: {float(values[row])!r})",
            source,
        )


def require_positions(df: pd.DataFrame, stage: str, source: str = "<table>") -> None:
    """SchemaError unless every row has ``lat, lon``: null positions (``detect --boxes-only``,
    photographs without GPS) can be scored as boxes but not tracked or condensed."""
    missing = df["lat"].isna() | df["lon"].isna()
    if missing.any():
        row = int(np.flatnonzero(missing.to_numpy())[0])
        raise SchemaError(
            f"columns 'lat', 'lon': {int(missing.sum())} row(s) have no position (null, first at "
            f"row {row}: "
            f"a 'detect --boxes-only' table?); {stage} needs positions",
            source,
        )


def _written_kind(schema: pa.Schema) -> str | None:
    meta = read_metadata_from_schema(schema)
    kind = meta.get("table")
    return kind if isinstance(kind, str) else None


def read_metadata_from_schema(schema: pa.Schema) -> dict:
    raw = (schema.metadata or {}).get(METADATA_KEY)
    if not raw:
        return {}
    try:
        meta = json.loads(raw)
    except ValueError:
        return {}
    return meta if isinstance(meta, dict) else {}


# --------------------------------------------------------------------------- pandas bridge


def to_arrow(df: pd.DataFrame, kind: str | TableSchema, source: str = "<table>") -> pa.Table:
    """A DataFrame to an Arrow table of ``kind`` (declared columns cast, extras kept)."""
    schema = get_schema(kind)
    missing = [n for n in schema.names if n not in df.columns]
    if missing:
        raise SchemaError(
            f"missing column(s) {', '.join(missing)} of the {schema.name!r} table", source
        )
    df = df.reset_index(drop=True)
    arrays, fields = [], []
    for col in schema.columns:
        try:
            arrays.append(pa.array(df[col.name], type=col.type, from_pandas=True))
        except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, ValueError) as err:
            raise SchemaError(
                f"column {col.name!r} of the {schema.name!r} table: expected {_describe(col.type)} "
                f"values ({str(err).splitlines()[0]})",
                source,
            ) from None
        fields.append(pa.field(col.name, col.type))
    extra = [c for c in df.columns if c not in schema.names]
    if extra:
        rest = pa.Table.from_pandas(df[extra], preserve_index=False)
        arrays.extend(rest.columns)
        fields.extend(rest.schema)
    return conform(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), schema, source)


def to_pandas(table: pa.Table) -> pd.DataFrame:
    """An Arrow table to a DataFrame with plain numpy dtypes (object for strings)."""
    df = table.to_pandas(types_mapper=None, strings_to_categorical=False)
    for name in table.column_names:
        if _family(table.schema.field(name).type) == "string":
            df[name] = df[name].astype(object)
    return df


def empty_frame(kind: str | TableSchema) -> pd.DataFrame:
    """An empty DataFrame with the declared columns of ``kind`` and their dtypes."""
    schema = get_schema(kind)
    table = pa.Table.from_pylist(
        [], schema=pa.schema([pa.field(c.name, c.type) for c in schema.columns])
    )
    return to_pandas(table)


# --------------------------------------------------------------------------- read / write


def read_table(source: str | Path, kind: str | TableSchema) -> pd.DataFrame:
    """Read and check a Parquet table; ``"-"`` reads standard input.

    The returned DataFrame carries the file's signhunter metadata in ``df.attrs["signhunter"]``.
    """
    schema = get_schema(kind)
    name = "<stdin>" if str(source) == STDIO else str(source)
    try:
        if str(source) == STDIO:
            if sys.stdin is None or sys.stdin.isatty():
                raise InputError(
                    f"no {schema.name} table given: name a file, or pipe one into standard input"
                )
            data = sys.stdin.buffer.read()
            if not data:
                raise InputError("standard input is empty (did the previous stage fail?)", name)
            table = pq.read_table(io.BytesIO(data))
        else:
            path = Path(source)
            if not path.exists():
                raise InputError("no such file", name)
            if path.is_dir():
                raise InputError(f"is a folder, expected a {schema.name} Parquet file", name)
            table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as err:
        raise InputError(
            f"not a readable Parquet file ({str(err).splitlines()[0]})", name
        ) from None
    table = conform(table, schema, name)
    df = to_pandas(table)
    df.attrs["signhunter"] = read_metadata_from_schema(table.schema)
    return df


def write_table(
    df: pd.DataFrame | pa.Table,
    dest: str | Path,
    kind: str | TableSchema,
    metadata: dict | None = None,
) -> str:
    """Check and write a table atomically; ``"-"`` writes to standard output.

    ``metadata`` (JSON-serialisable) is stored in the file with the table kind and version, and
    read back into ``df.attrs["signhunter"]``. Returns where it went, for summaries.
    """
    schema = get_schema(kind)
    table = df if isinstance(df, pa.Table) else to_arrow(df, schema, str(dest))
    table = conform(table, schema, str(dest))
    meta = dict(metadata or {})
    meta.update({"table": schema.name, "signhunter_version": __version__})
    merged = dict(table.schema.metadata or {})
    merged.pop(b"pandas", None)  # pandas' index bookkeeping does not belong in an exchange file
    merged[METADATA_KEY] = json.dumps(meta, sort_keys=True).encode()
    table = table.replace_schema_metadata(merged)
    if str(dest) == STDIO:
        buf = io.BytesIO()
        pq.write_table(table, buf)
        sys.stdout.buffer.write(buf.getvalue())
        sys.stdout.buffer.flush()
        return "<stdout>"
    path = Path(dest)
    atomic_write(path, lambda f: pq.write_table(table, f))
    return str(path)


def atomic_write(path: Path, write) -> None:
    """Call ``write(file_object)`` on a temporary file beside ``path``, then rename it over.

    A crash at any point leaves either the old file or the new one, never half of one.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.exists():
        raise InputError("folder does not exist", parent)
    if path.is_dir():
        raise OutputError("is a folder; give a file name to write", path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent)
    except OSError as err:
        raise output_error(err, path) from None
    try:
        # mkstemp makes the file owner-only; give it the mode a plain open() would have
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(err, OSError):  # a full disk, a folder gone read-only mid-write
            raise output_error(err, path) from None
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write(Path(path), lambda f: f.write(text.encode()))


def check_output(path: Path | str, folder: bool = False) -> None:
    """Refuse, before any work, an output that cannot be written: a file name that is a
    folder (``folder``: a run folder that is a file), a parent folder that is missing (a run
    folder's parents are made) or not writable. The write itself maps what is left (a full
    disk) to one line too (:func:`atomic_write`)."""
    path = Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            raise OutputError("is a file; give a folder for the run", path)
        where = path
        while not where.exists():  # the nearest folder that exists is where it is made
            where = where.parent
    else:
        if path.is_dir():
            raise OutputError("is a folder; give a file name to write", path)
        where = path.parent if str(path.parent) else Path(".")
        if not where.is_dir():
            raise InputError("folder does not exist", where)
    if not os.access(where, os.W_OK):
        raise OutputError("cannot write here: permission denied", where)


def resolve_output(output: Path | str | None, what: str = "table") -> str:
    """Where a stage writes: ``-o`` if given, else standard output when it is not a terminal."""
    if output is not None:
        if str(output) != STDIO:
            check_output(output)
        return str(output)
    if sys.stdout is not None and not sys.stdout.isatty():
        return STDIO
    raise ConfigError(f"no output for the {what}: give -o FILE, or pipe it into the next stage")
