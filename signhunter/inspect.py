"""A summary of a :class:`~signhunter.io.segments.Survey`: what a user checks before ``detect``.

:func:`summarise` counts segments, frames, annotated signs, classes, side values and
assemblies, measures the GPS extent and the spacing between consecutive frames (Haversine,
R = 6,371,000 m, as the paper reports distances), and groups the problems by kind. It returns
a frozen dataclass and prints nothing; ``signhunter inspect`` renders it.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass

import numpy as np

from signhunter.geo import haversine_m
from signhunter.io.problems import SKIPS_FRAME, SKIPS_OBJECT
from signhunter.io.segments import Survey

_NUMERIC_PREFIX = re.compile(r"^\d+_(.+)$")


@dataclass(frozen=True)
class Spacing:
    """Distances in metres between consecutive frames of each segment."""

    n: int
    median: float
    p5: float
    p95: float
    max: float


@dataclass(frozen=True)
class Extent:
    """The latitude/longitude box of every camera position, in degrees."""

    lat_min: float
    lat_max: float
    lon_min: float
    lon_max: float


@dataclass(frozen=True)
class SurveySummary:
    segments: int
    segment_kinds: tuple[tuple[str, int], ...]  # ("arts", 3), ("exif", 1)
    frames: int
    frames_skipped: int
    heading_sources: tuple[tuple[str, int], ...]  # ("xml", 120), ("trajectory", 29)
    annotations: int
    objects_skipped: int
    signs: int  # distinct (segment, sign_id)
    classes: int
    top_classes: tuple[tuple[str, int], ...]  # by annotation count, most first
    side_values: tuple[tuple[str, int], ...]  # raw <side> text (or side) -> annotations
    assembly_annotations: int
    assembly_signs: int  # distinct signs with assembly True
    prefixed_groups: int  # ids "N_rest" sharing "rest" with another id: signs of one post
    extent: Extent | None
    spacing: Spacing | None
    problems: int
    problems_by_kind: tuple[tuple[str, int], ...]  # most first
    # each file named by a problem, in order, once: (path, its first message, its problem count)
    bad_files: tuple[tuple[str, str, int], ...]
    frames_without_gps: int = 0  # box-only frames (photographs with boxes, no GPS)

    @property
    def ok(self) -> bool:
        return self.problems == 0


def _counts(values, top: int | None = None) -> tuple[tuple[str, int], ...]:
    c = Counter(values)
    return tuple(sorted(c.items(), key=lambda kv: (-kv[1], str(kv[0]))))[:top]


def frame_spacing(frames) -> np.ndarray:
    """Haversine distance (m) between consecutive frames (by ``frame``) of each segment."""
    gaps = []
    for _, seg in frames.sort_values(["segment", "frame"]).groupby("segment", sort=False):
        lat = seg["camera_lat"].to_numpy(np.float64)
        lon = seg["camera_lon"].to_numpy(np.float64)
        if len(lat) > 1:
            gaps.append(haversine_m(lat[:-1], lon[:-1], lat[1:], lon[1:]))
    return np.concatenate(gaps) if gaps else np.zeros(0)


def summarise(survey: Survey, top_classes: int = 10) -> SurveySummary:
    """Summarise ``survey`` (see the module doc); ``top_classes`` bounds the class list."""
    frames, ann = survey.frames, survey.annotations
    extent = None
    placed = frames[frames["camera_lat"].notna() & frames["camera_lon"].notna()]
    unplaced = len(frames) - len(placed)
    frames_with_gps = frames
    frames = placed
    if len(frames):
        extent = Extent(
            float(frames["camera_lat"].min()),
            float(frames["camera_lat"].max()),
            float(frames["camera_lon"].min()),
            float(frames["camera_lon"].max()),
        )
    gaps = frame_spacing(frames)
    spacing = None
    if len(gaps):
        p5, med, p95 = np.percentile(gaps, [5, 50, 95])
        spacing = Spacing(len(gaps), float(med), float(p5), float(p95), float(gaps.max()))

    frames = frames_with_gps
    sources = frames["heading_source"] if "heading_source" in frames else []
    side_col = "side_raw" if "side_raw" in ann else "side"
    sides = [s if s else "(none)" for s in ann[side_col]] if len(ann) else []
    signs = ann[["segment", "sign_id"]].drop_duplicates() if len(ann) else ann
    asm = ann[ann["assembly"].astype(bool)] if len(ann) else ann

    groups = Counter()
    for seg, sid in signs.itertuples(index=False) if len(signs) else ():
        m = _NUMERIC_PREFIX.match(str(sid))
        if m:
            groups[(seg, m.group(1))] += 1

    files: dict[str, list] = {}
    for p in survey.problems:
        files.setdefault(p.path, [p.message, 0])[1] += 1
    return SurveySummary(
        segments=len(survey.segments),
        segment_kinds=_counts(s.kind for s in survey.segments),
        frames=len(frames),
        frames_skipped=sum(p.skips == SKIPS_FRAME for p in survey.problems),
        heading_sources=_counts(sources),
        annotations=len(ann),
        objects_skipped=sum(p.skips == SKIPS_OBJECT for p in survey.problems),
        signs=len(signs),
        classes=int(ann["label"].nunique()) if len(ann) else 0,
        top_classes=_counts(ann["label"], top_classes) if len(ann) else (),
        side_values=_counts(sides),
        assembly_annotations=len(asm),
        assembly_signs=len(asm[["segment", "sign_id"]].drop_duplicates()) if len(asm) else 0,
        prefixed_groups=sum(1 for n in groups.values() if n > 1),
        extent=extent,
        spacing=spacing,
        problems=len(survey.problems),
        problems_by_kind=_counts(p.kind for p in survey.problems),
        bad_files=tuple((path, msg, n) for path, (msg, n) in files.items()),
        frames_without_gps=unplaced,
    )
