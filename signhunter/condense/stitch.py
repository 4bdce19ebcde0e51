"""Stitching broken tracks before condensing: one sign, one track.

At one frame a second a sign is seen in about six frames; a track that loses it (a miss longer
than the tracker's ``max_gap``, or one wrong association) leaves two tracks of the same sign,
and condensing turns them into two signs a few metres apart: one true positive and one false
positive. Two tracks are the same sign when their signs (the weighted average of their
detections, docs/condense.md) lie within ``radius_m`` of each other, they carry the same label,
and they **never share a frame** (two detections in one frame are two signs: a pair of identical
signs on both sides of a road, or two of an assembly). Pairs are joined closest first, and a
join is refused when the joined tracks would share a frame (union-find over clusters, each
keeping the set of its frames).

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


def stitch_tracks(tracks: pd.DataFrame, config: CondenseConfig) -> tuple[pd.DataFrame, int]:
    """``(tracks with stitched track ids, number of joins)``; no-op when
    ``config.stitch_radius_m`` is 0."""
    radius = config.stitch_radius_m
    if radius <= 0 or tracks.empty:
        return tracks, 0
    weighted = WeightedAverage()
    info = []  # (track_id, segment, label, lat, lon, frames)
    for track_id, group in tracks.groupby("track_id", sort=True):
        track = Track.from_frame(int(track_id), str(group["segment"].iloc[0]), group)
        est = weighted.estimate(track, config)
        info.append((int(track_id), track.segment, est.label, est.lat, est.lon, set(track.frame)))
    parent = {t[0]: t[0] for t in info}
    frames = {t[0]: t[5] for t in info}

    def root(t: int) -> int:
        while parent[t] != t:
            parent[t] = parent[parent[t]]
            t = parent[t]
        return t

    joins = 0
    by_key: dict[tuple[str, str], list[int]] = {}
    for i, t in enumerate(info):
        by_key.setdefault((t[1], t[2]), []).append(i)
    for members in by_key.values():
        if len(members) < 2:
            continue
        lat = np.array([info[i][3] for i in members])
        lon = np.array([info[i][4] for i in members])
        d = haversine_m(lat[:, None], lon[:, None], lat[None, :], lon[None, :])
        a, b = np.triu_indices(len(members), k=1)
        close = d[a, b] <= radius
        order = np.argsort(d[a, b][close], kind="stable")
        for k in order:
            ra, rb = root(info[members[a[close][k]]][0]), root(info[members[b[close][k]]][0])
            if ra == rb or frames[ra] & frames[rb]:
                continue  # already one, or they share a frame: two signs
            keep, drop = min(ra, rb), max(ra, rb)
            parent[drop] = keep
            frames[keep] = frames[keep] | frames.pop(drop)
            joins += 1
    if not joins:
        return tracks, 0
    out = tracks.copy()
    out["track_id"] = np.array([root(int(t)) for t in out["track_id"]], dtype=np.int64)
    return out, joins
