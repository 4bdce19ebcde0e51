"""What ``signhunter export`` needs to export a changes table like a signs table."""

from __future__ import annotations

from pathlib import Path


def written_kind(source: str | Path) -> str | None:
    """The table kind a signhunter Parquet file says it is (``signs``, ``changes``, ...), or
    None for standard input, a missing or unreadable file, or one without signhunter metadata
    (reading it then reports the problem)."""
    import pyarrow.parquet as pq

    from signhunter.tables import STDIO, read_metadata_from_schema

    if str(source) == STDIO or not Path(source).is_file():
        return None
    try:
        kind = read_metadata_from_schema(pq.read_schema(source)).get("table")
    except (OSError, ValueError):
        return None
    return kind if isinstance(kind, str) else None


def export_kind(source: str | Path) -> str:
    """``changes`` for a changes table, else ``signs`` (what export reads ``source`` as)."""
    return "changes" if written_kind(source) == "changes" else "signs"
