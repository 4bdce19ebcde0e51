"""The one shape of every stage: what it returns and how it reports progress.

Each stage (``detect``, ``track``, ``condense``, ``evaluate``) is one library function over typed
tables that returns a :class:`StageResult`: its table, its typed summary (what its command's
closing line says) and the metadata the table is written with (:mod:`signhunter.metadata`), so
a stage writes the same file whether its command or ``signhunter run`` called it. Long work
reports through a :class:`Progress` callable. The commands and :func:`~signhunter.pipeline.
run_pipeline` parse, call, write and display; they build nothing of a stage's own.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Generic, Protocol, TypeVar

import pandas as pd

# the table each stage writes (signhunter.schema)
TABLES = {
    "detect": "detections",
    "track": "tracks",
    "condense": "signs",
    "evaluate": "matches",
    "changes": "changes",
}

SummaryT = TypeVar("SummaryT")


class Progress(Protocol):
    """``progress(done, total, info)``: ``done`` of ``total`` units (frames, detections, tracks)
    finished; ``info`` a short note for the display ("412 detections")."""

    def __call__(self, done: int, total: int, info: str = "") -> None: ...


def no_progress(done: int, total: int, info: str = "") -> None:
    """The :class:`Progress` of a caller that shows none."""


@dataclass
class StageResult(Generic[SummaryT]):
    """A stage's table, its summary and the metadata its table carries."""

    stage: str
    table: pd.DataFrame
    summary: SummaryT
    metadata: dict

    def __post_init__(self):
        if self.stage not in TABLES:
            from signhunter.errors import unknown_name

            raise unknown_name("stage", self.stage, TABLES)
        if not isinstance(self.table, pd.DataFrame):
            raise TypeError(f"a stage's table is a DataFrame, got {type(self.table).__name__}")
        if self.metadata.get("stage", self.stage) != self.stage:
            raise ValueError(
                f"the {self.stage} stage's metadata names stage {self.metadata['stage']!r}"
            )

    @property
    def table_kind(self) -> str:
        """The schema of :attr:`table` (``detections``, ``tracks``, ``signs``, ``matches``)."""
        return TABLES[self.stage]

    def write(self, path: str | Path | None) -> str:
        """Write the table atomically with its metadata (``None``/``-``: standard output);
        where it went."""
        from signhunter.tables import write_table

        return write_table(self.table, path, self.table_kind, metadata=self.metadata)
