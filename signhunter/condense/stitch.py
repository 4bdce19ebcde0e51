"""Stitching broken tracks before condensing: one sign, one track.

At one frame a second a sign is seen in about six frames; a track that loses it (a miss longer
than the tracker's ``max_gap``, or one wrong association) leaves two tracks of the same sign,
and condensing turns them into two signs a few metres apart: one true positive and one false
positive. Two tracks whose signs (the weighted average of their detections, docs/condense.md)
lie within ``stitch_radius_m`` of each other are the same sign when either

- they **never share a frame** (two detections in one frame are two signs: a pair of identical
  signs on both sides of a road, or two of an assembly) and carry labels of one MUTCD series
  (the code before its last dash: ``D10-1``, ``D10-2`` and ``D10-3`` are the mile markers 1, 2
  and 3, one green plate whose digit the classifier misreads from afar; ``R2-125`` and
  ``R2-135`` two speed limits); with ``stitch_series`` off the labels must be equal; or
- in **every frame they share, their boxes overlap** by an IoU of at least
  ``stitch_overlap_iou``, whatever their labels: one sign boxed twice in one frame (a second
  box the class-wise suppression kept because the classifier named it otherwise). Two signs
  of an assembly stand side by side or one above the other and never overlap so (0: off).

Pairs are joined closest first, and a join is refused when the joined tracks would break
either rule (union-find over clusters, each keeping its boxes per frame). The series rule, the
overlap rule and its 0.5 were chosen on data/val and data/val2 (docs/results.md, "Duplicates").

Input contract: a ``tracks`` DataFrame (the ``tracks`` table's columns); returns the same rows
with ``track_id`` replaced by the smallest id of each stitched group (other ids unchanged).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.condense.base import Track
from signhunter.condense.config import CondenseConfig
from signhunter.condense.weighted import WeightedAverage
from signhunter.geo import haversine_m


def label_series(label: str) -> str:
    """The MUTCD series of a code: what comes before its last dash (``D10-2`` -> ``D10``;
    a label without a dash is its own series)."""
    head, dash, _ = str(label).rpartition("-")
    return head if dash and head else str(label)


def min_iou(a: np.ndarray, b: np.ndarray) -> float:
    """The smallest IoU between any box of ``a`` (k, 4) and any box of ``b`` (m, 4)."""
    x1 = np.maximum(a[:, None, 0], b[None, :, 0])
    y1 = np.maximum(a[:, None, 1], b[None, :, 1])
    x2 = np.minimum(a[:, None, 2], b[None, :, 2])
    y2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return float((inter / np.maximum(union, 1e-9)).min())


def _frame_boxes(group: pd.DataFrame) -> dict[int, np.ndarray]:
    xy = group[["frame", "x1", "y1", "x2", "y2"]].to_numpy(np.float64)
    return {int(f): xy[xy[:, 0] == f, 1:] for f in np.unique(xy[:, 0])}


def stitch_tracks(tracks: pd.DataFrame, config: CondenseConfig) -> tuple[pd.DataFrame, int]:
    """``(tracks with stitched track ids, number of joins)``; no-op when
    ``config.stitch_radius_m`` is 0."""
    radius = config.stitch_radius_m
    if radius <= 0 or tracks.empty:
        return tracks, 0
    weighted = WeightedAverage()
    info = []  # (track_id, segment, label, lat, lon)
    boxes: dict[int, dict[int, np.ndarray]] = {}  # cluster root -> frame -> its boxes
    for track_id, group in tracks.groupby("track_id", sort=True):
        track = Track.from_frame(int(track_id), str(group["segment"].iloc[0]), group)
        est = weighted.estimate(track, config)
        info.append((int(track_id), track.segment, est.label, est.lat, est.lon))
        boxes[int(track_id)] = _frame_boxes(group)
    parent = {t[0]: t[0] for t in info}
    key = label_series if config.stitch_series else str

    def root(t: int) -> int:
        while parent[t] != t:
            parent[t] = parent[parent[t]]
            t = parent[t]
        return t

    def joinable(ra: int, rb: int, same_labels: bool) -> bool:
        shared = boxes[ra].keys() & boxes[rb].keys()
        if not shared:
            return same_labels
        iou = config.stitch_overlap_iou
        return iou > 0 and all(min_iou(boxes[ra][f], boxes[rb][f]) >= iou for f in shared)

    joins = 0
    by_segment: dict[str, list[int]] = {}
    for i, t in enumerate(info):
        by_segment.setdefault(t[1], []).append(i)
    for members in by_segment.values():
        if len(members) < 2:
            continue
        lat = np.array([info[i][3] for i in members])
        lon = np.array([info[i][4] for i in members])
        d = haversine_m(lat[:, None], lon[:, None], lat[None, :], lon[None, :])
        a, b = np.triu_indices(len(members), k=1)
        close = d[a, b] <= radius
        order = np.argsort(d[a, b][close], kind="stable")
        for k in order:
            ia, ib = members[a[close][k]], members[b[close][k]]
            ra, rb = root(info[ia][0]), root(info[ib][0])
            if ra == rb or not joinable(ra, rb, key(info[ia][2]) == key(info[ib][2])):
                continue  # already one; or two signs (apart in a shared frame, other labels)
            keep, drop = min(ra, rb), max(ra, rb)
            parent[drop] = keep
            for f, bx in boxes.pop(drop).items():
                boxes[keep][f] = np.vstack([boxes[keep][f], bx]) if f in boxes[keep] else bx
            joins += 1
    if not joins:
        return tracks, 0
    out = tracks.copy()
    out["track_id"] = np.array([root(int(t)) for t in out["track_id"]], dtype=np.int64)
    return out, joins
