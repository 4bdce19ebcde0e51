"""A survey's sightings: every box down to a low cut, beside the detections at the usual one.

The detections a survey is tracked and mapped from are its boxes at ``detect``'s cut
(``det_score x sign_score`` >= 0.5). A sign that was not mapped may still have been *seen*:
boxed in a frame or two under the cut, the place and label telling that it stood there. Change
detection asks exactly that of the other survey before it calls a sign removed or added
(:mod:`signhunter.changes.evidence`), so ``run`` (and ``detect --sightings``) detects once at
the lower ``sightings_threshold`` and keeps both tables: the rows at the cut, numbered again,
are the detections (the boxes a pass at the cut gives: candidates under the cut can neither
survive it nor suppress a box over it), and every row is the sightings table
(``sightings.parquet``; a ``detections`` table, its metadata's ``score_threshold`` the lower
cut and ``role`` ``sightings``). A detection cut under the sightings threshold makes the pass
at the cut, and the sightings the boxes of it that reach their threshold.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from signhunter.detect.config import DEFAULT_SIGHTINGS_THRESHOLD
from signhunter.stages import StageResult

__all__ = [
    "DEFAULT_SIGHTINGS_THRESHOLD",
    "SIGHTINGS_FILE",
    "check_sightings_threshold",
    "detect_config_for_sightings",
    "split_sightings",
]

SIGHTINGS_FILE = "sightings.parquet"


def check_sightings_threshold(value: float) -> None:
    """A sightings threshold is a score in (0, 1] (a cut of 0 would keep every candidate the
    detector scores)."""
    from signhunter.errors import ConfigError

    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not ok or not 0.0 < value <= 1.0:
        raise ConfigError(f"sightings threshold {value!r}: expected a number in (0, 1]")


def detect_config_for_sightings(config, sightings_threshold: float):
    """The ``DetectConfig`` to detect with: ``config`` at the lower of its cut and the
    sightings threshold."""
    check_sightings_threshold(sightings_threshold)
    low = min(float(sightings_threshold), config.score_threshold)
    return replace(config, score_threshold=low)


def split_sightings(
    result: StageResult, cut: float, sightings_threshold: float
) -> tuple[StageResult, StageResult]:
    """A detect result made at ``min(cut, sightings_threshold)`` -> (the detections, the
    sightings): the rows whose ``det_score x sign_score`` (``score`` of a one-stage model)
    reaches ``cut``, and those that reach ``sightings_threshold``. Each keeps its rows' order,
    ``detection_id`` running again from 0, its metadata's ``score_threshold`` its own cut (the
    sightings' marked ``role: sightings``) and the summary's count its own."""
    return _rows_at(result, cut, {}), _rows_at(result, sightings_threshold, {"role": "sightings"})


def _rows_at(result: StageResult, cut: float, extra: dict) -> StageResult:
    from signhunter.detect.stage import sign_here_score

    table = result.table
    keep = sign_here_score(table).to_numpy(np.float64) >= cut if len(table) else np.zeros(0, bool)
    rows = table[keep].reset_index(drop=True)
    rows["detection_id"] = np.arange(len(rows), dtype=np.int64)
    rows.attrs = dict(table.attrs)
    meta = dict(result.metadata, score_threshold=float(cut), **extra)
    return StageResult("detect", rows, replace(result.summary, detections=len(rows)), meta)
