"""Load a run folder into a :class:`RunData`: the only module of the report that opens files.

A run folder (docs/report.md) holds what the stages wrote:

- ``signs.parquet`` (the ``signs`` table; required),
- ``detections.parquet`` (``detections``; its metadata ``segments`` maps each segment name to
  its absolute folder, so a frame is ``folder / image``),
- ``tracks.parquet`` (``tracks``),
- with truth: ``metrics.json`` (evaluate's counts and GPS errors, overall, ``per_class`` and
  ``per_segment``) and ``matches.parquet`` (``matches``),
- optionally ``annotations.parquet`` (``annotations``): the truth boxes drawn on the frames;
  without it, the annotations of the shown frames' own segment folders (ARTS layout) are used.

Every file but ``signs.parquet`` may be missing; :attr:`RunData.missing` names the ones that are,
and the page says so. A file that is there but unreadable is an error naming it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.errors import InputError
from signhunter.report.changes_map import read_scores
from signhunter.report.config import ReportConfig
from signhunter.report.frames import FrameKey, select_frames
from signhunter.tables import read_table

SIGNS_FILE = "signs.parquet"
DETECTIONS_FILE = "detections.parquet"
TRACKS_FILE = "tracks.parquet"
MATCHES_FILE = "matches.parquet"
METRICS_FILE = "metrics.json"
ANNOTATIONS_FILE = "annotations.parquet"
CHANGES_FILE = "changes.parquet"  # a year of a multi-year run: the changes since the year before
CHANGES_SCORES_FILE = "changes.json"

# the files the page reports as missing when absent, in the order of the pipeline
OPTIONAL_FILES = (DETECTIONS_FILE, TRACKS_FILE, METRICS_FILE, MATCHES_FILE)


@dataclass(frozen=True)
class FrameImage:
    """One frame chosen for the page: its key, the file, the pixels (RGB) or why there are none."""

    key: FrameKey
    path: Path | None
    pixels: np.ndarray | None
    problem: str = ""


@dataclass(frozen=True)
class RunData:
    """Everything the page is built from. Absent inputs are ``None`` and named in ``missing``.

    ``annotations``: truth boxes for the frames shown; ``truth_source`` says where they came from.
    ``segment_roots``: segment name -> folder, from the detections' (or tracks') metadata.
    ``problems``: one line per item that could not be used (an unreadable frame, say).
    """

    run_dir: Path
    signs: pd.DataFrame
    detections: pd.DataFrame | None = None
    tracks: pd.DataFrame | None = None
    matches: pd.DataFrame | None = None
    metrics: dict | None = None
    annotations: pd.DataFrame | None = None
    truth_source: str = ""
    segment_roots: dict[str, Path] = field(default_factory=dict)
    frames: tuple[FrameImage, ...] = ()
    missing: tuple[str, ...] = ()
    problems: tuple[str, ...] = ()
    # a year of a multi-year run: the changes since the year before (signhunter.changes.years)
    changes: pd.DataFrame | None = None
    changes_scores: dict | None = None

    @property
    def segments(self) -> list[str]:
        """Every segment named by any table, sorted."""
        names: set[str] = set(self.signs["segment"].astype(str))
        for df in (self.detections, self.matches):
            if df is not None:
                names.update(df["segment"].astype(str))
        return sorted(names)


def load_run(
    run_dir: str | Path,
    config: ReportConfig | None = None,
    annotations: str | Path | None = None,
) -> RunData:
    """Read the run folder ``run_dir``; ``annotations`` overrides ``RUN_DIR/annotations.parquet``.

    Raises :class:`InputError` when ``run_dir`` is not a folder, ``signs.parquet`` is missing, or
    a file that is present cannot be read (a SchemaError for a table with the wrong columns).
    """
    config = config or ReportConfig()
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise InputError("no such run folder", run_dir)
    if not run_dir.is_dir():
        raise InputError("is a file, expected a run folder (holding signs.parquet)", run_dir)
    signs_path = run_dir / SIGNS_FILE
    if not signs_path.exists():
        raise InputError(f"no {SIGNS_FILE} in the run folder (run condense first)", run_dir)
    signs = read_table(signs_path, "signs")

    def optional(name: str, kind: str) -> pd.DataFrame | None:
        path = run_dir / name
        return read_table(path, kind) if path.exists() else None

    detections = optional(DETECTIONS_FILE, "detections")
    tracks = optional(TRACKS_FILE, "tracks")
    matches = optional(MATCHES_FILE, "matches")
    metrics = _read_metrics(run_dir / METRICS_FILE) if (run_dir / METRICS_FILE).exists() else None
    ann_path = Path(annotations) if annotations is not None else run_dir / ANNOTATIONS_FILE
    if annotations is not None and not ann_path.exists():
        raise InputError("no such file", ann_path)
    truth = read_table(ann_path, "annotations") if ann_path.exists() else None
    truth_source = str(ann_path) if truth is not None else ""
    changes = optional(CHANGES_FILE, "changes")
    scores_path = run_dir / CHANGES_SCORES_FILE
    changes_scores = read_scores(scores_path) if scores_path.exists() else None

    missing = tuple(
        n
        for n, v in zip(OPTIONAL_FILES, (detections, tracks, metrics, matches), strict=True)
        if v is None
    )
    located = detections if detections is not None else tracks
    roots = _segment_roots(located, run_dir)
    problems: list[str] = []
    frames: list[FrameImage] = []
    if located is not None and config.n_frames > 0:
        for key in select_frames(located, config.n_frames):
            frame = _read_frame(key, roots)
            if frame.problem:
                problems.append(frame.problem)
            frames.append(frame)
    if truth is None and frames:
        truth = _segment_truth(sorted({f.key.segment for f in frames}), roots, problems)
        truth_source = "the segment folders" if truth is not None else ""
    return RunData(
        run_dir=run_dir,
        signs=signs,
        detections=detections,
        tracks=tracks,
        matches=matches,
        metrics=metrics,
        annotations=truth,
        truth_source=truth_source,
        segment_roots=roots,
        frames=tuple(frames),
        missing=missing,
        problems=tuple(problems),
        changes=changes,
        changes_scores=changes_scores,
    )


def _segment_roots(df: pd.DataFrame | None, run_dir: Path) -> dict[str, Path]:
    """Segment name -> folder from a table's metadata; a relative folder is taken from the run."""
    from signhunter.io.segments import SegmentFolders

    if df is None:
        return {}
    meta = df.attrs.get("signhunter", {}).get("segments", {})
    folders = SegmentFolders(meta, None, base=run_dir)
    return dict(folders.known)


def _segment_truth(
    segments: list[str], roots: dict[str, Path], problems: list[str]
) -> pd.DataFrame | None:
    """The annotations that the shown frames' own segment folders hold (ARTS or synthetic).

    Each folder is read as one segment and its rows renamed to the run's segment name; a folder
    without annotations (geotagged JPEGs) adds nothing. ``None`` when no folder has any.
    """
    from signhunter.io.segments import read_survey

    parts = []
    for name in segments:
        root = roots.get(name)
        if root is None or not root.is_dir():
            continue
        try:
            survey = read_survey([root])
        except InputError as err:
            problems.append(f"{err}; no truth boxes for segment {name!r}")
            continue
        if not survey.annotations.empty:
            parts.append(survey.annotations.assign(segment=name))
    return pd.concat(parts, ignore_index=True) if parts else None


def _read_frame(key: FrameKey, roots: dict[str, Path]) -> FrameImage:
    from signhunter.io.images import read_image

    root = roots.get(key.segment)
    if root is None:
        return FrameImage(
            key,
            None,
            None,
            f"{key.segment}/{key.image}: no folder recorded for segment "
            f"{key.segment!r} in the detections' metadata; frame not shown",
        )
    path = root / key.image
    try:
        pixels = read_image(path)
    except InputError as err:
        return FrameImage(key, path, None, f"{err}; frame not shown")
    return FrameImage(key, path, pixels)


def _read_metrics(path: Path) -> dict:
    """``metrics.json``: a JSON object; numbers may be null (undefined ratios)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InputError("not a UTF-8 text file, expected JSON metrics", path) from None
    except json.JSONDecodeError as err:
        raise InputError(f"not valid JSON ({err.msg} at line {err.lineno})", path) from None
    if not isinstance(data, dict):
        raise InputError(f"expected a JSON object of metrics, found {type(data).__name__}", path)
    for key in ("per_class", "per_segment"):
        value = data.get(key, {})
        if not isinstance(value, dict) or not all(isinstance(v, dict) for v in value.values()):
            raise InputError(f"{key!r} must map names to objects of metrics", path)
    for scope, values in _scopes(data):
        for name, value in values.items():
            if value is not None and not isinstance(value, (int, float, str, list, dict)):
                raise InputError(f"{scope}{name!r} has an unexpected value {value!r}", path)
            if isinstance(value, float) and not math.isfinite(value):
                raise InputError(f"{scope}{name!r} is not a finite number", path)
    return data


def _scopes(data: dict):
    yield "", {k: v for k, v in data.items() if k not in ("per_class", "per_segment")}
    for key in ("per_class", "per_segment"):
        for name, values in data.get(key, {}).items():
            yield f"{key}[{name!r}].", values
