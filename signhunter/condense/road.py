"""The road at each sign, read from the survey's own camera path.

A sign's side of the road and the traffic it faces belong to the road where the sign stands,
not to the places it was seen from. On a curve they differ: a sign on the right of a road that
bends left stands left of the heading of a camera 60 m back, and the camera headings that saw
it point 20-70 degrees away from the road at the sign (measured on data/val3: ten of its 132
true positives got the wrong side that way, docs/results.md, "The road at the sign").

The vehicle drives past (or up to) every sign it sees, so the camera poses nearest a sign tell
the road's direction where the sign stands. :func:`road_at` takes every frame of a segment that
the tracks table holds (the pose of each frame with a detection), and for each sign its ``k``
nearest poses (flat east/north distance ``d_j``), weighted ``1 / (1 + d_j)``:

- ``heading_deg``: the weighted circular mean of their headings, the direction of travel there;
- ``left_m``: the weighted mean of the sign's lateral offset from each pose (positive to the
  left of its heading: ``l = -e cos h + n sin h`` for the sign at ``(e, n)`` metres east/north
  of a pose of heading ``h``, the camera frame of docs/geodesy.md).

Input contract: arrays and DataFrames only (no files); a segment's poses come from the tracks
rows of that segment.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from signhunter.geo import local_en

NEAREST_POSES = 2  # the two poses either side of where the vehicle passes the sign


def segment_poses(tracks: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Per segment, one row per frame (``frame``, ``camera_lat``, ``camera_lon``,
    ``camera_heading``), in frame order."""
    cols = ["frame", "camera_lat", "camera_lon", "camera_heading"]
    out = {}
    for segment, group in tracks.groupby("segment", sort=False):
        out[str(segment)] = group[cols].drop_duplicates("frame").sort_values("frame")
    return out


def road_at(poses: pd.DataFrame, lat, lon, k: int = NEAREST_POSES) -> tuple[np.ndarray, np.ndarray]:
    """``(heading_deg, left_m)`` of the road at each position ``(lat, lon)`` (arrays), from
    one segment's ``poses`` (:func:`segment_poses`; module docstring)."""
    lat = np.atleast_1d(np.asarray(lat, dtype=np.float64))
    lon = np.atleast_1d(np.asarray(lon, dtype=np.float64))
    if poses.empty:
        raise ValueError("road_at: no camera poses")
    lat0 = float(poses["camera_lat"].iloc[0])
    lon0 = float(poses["camera_lon"].iloc[0])
    pe, pn = local_en(
        lat0,
        lon0,
        poses["camera_lat"].to_numpy(np.float64),
        poses["camera_lon"].to_numpy(np.float64),
    )
    xy = np.column_stack([np.asarray(pe, np.float64), np.asarray(pn, np.float64)])
    h = np.radians(poses["camera_heading"].to_numpy(np.float64))
    se, sn = local_en(lat0, lon0, lat, lon)
    k = max(1, min(int(k), len(xy)))
    dist, idx = cKDTree(xy).query(np.column_stack([se, sn]), k=k)
    dist = np.asarray(dist, np.float64).reshape(len(lat), k)
    idx = np.asarray(idx).reshape(len(lat), k)
    w = 1.0 / (1.0 + dist)
    w = w / w.sum(axis=1, keepdims=True)
    hh = h[idx]
    heading = np.degrees(np.arctan2((w * np.sin(hh)).sum(1), (w * np.cos(hh)).sum(1))) % 360.0
    de = np.asarray(se, np.float64)[:, None] - xy[idx, 0]
    dn = np.asarray(sn, np.float64)[:, None] - xy[idx, 1]
    left = (w * (-de * np.cos(hh) + dn * np.sin(hh))).sum(1)
    return heading, left
