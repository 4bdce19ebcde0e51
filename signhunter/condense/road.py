"""The road at each sign, read from the survey's own camera path.

A sign's side of the road and the traffic it faces belong to the road where the sign stands,
not to the places it was seen from. On a curve they differ: a sign on the right of a road that
bends left stands left of the heading of a camera 60 m back, and the camera headings that saw
it point 20-70 degrees away from the road at the sign (measured on data/val3: ten of its 132
true positives got the wrong side that way, docs/results.md, "The road at the sign").

The vehicle drives up to (and mostly past) every sign it sees, so the camera poses nearest a
sign tell the road's direction where the sign stands. :func:`road_at` takes the poses of a
segment that the tracks table holds (one per frame with a detection: a stretch with nothing
detected has none, so the nearest poses may all lie before the sign), and for each sign its
``k`` nearest poses (flat east/north distance ``d_j``), weighted ``1 / (1 + d_j)``, among those
turned less than :data:`MAX_TURN_DEG` from ``along_deg`` (the mean heading of the frames that
saw the sign: a road driven both ways in one segment has poses of the other pass, turned about
180 degrees, beside the sign; a corner turns 90):

- ``heading_deg``: the weighted circular mean of their headings, the direction of travel there;
- ``left_m``: the weighted mean of the sign's lateral offset from each pose (positive to the
  left of its heading: ``l = -e cos h + n sin h`` for the sign at ``(e, n)`` metres east/north
  of a pose of heading ``h``, the camera frame of docs/geodesy.md).

Input contract: arrays and DataFrames only (no files); a segment's poses come from the tracks
rows of that segment whose camera position and heading are finite. A sign at a non-finite
position, or with no pose to read, gets NaN (the caller keeps its own reading).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.geo import angle_diff_deg, local_en

NEAREST_POSES = 2  # the two poses nearest where the vehicle passes the sign
MAX_TURN_DEG = 120.0  # a pose turned more than this from the sign's own frames drives the other way
POSE_COLUMNS = ["frame", "camera_lat", "camera_lon", "camera_heading"]


def segment_poses(tracks: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Per segment, one row per frame (:data:`POSE_COLUMNS`) of finite position and heading, in
    frame order; a segment with none is left out."""
    out = {}
    for segment, group in tracks.groupby("segment", sort=False):
        poses = group[POSE_COLUMNS].drop_duplicates("frame").sort_values("frame")
        finite = np.isfinite(poses[POSE_COLUMNS[1:]].to_numpy(np.float64)).all(axis=1)
        if finite.any():
            out[str(segment)] = poses[finite]
    return out


def road_at(
    poses: pd.DataFrame, lat, lon, along_deg=None, k: int = NEAREST_POSES
) -> tuple[np.ndarray, np.ndarray]:
    """``(heading_deg, left_m)`` of the road at each position ``(lat, lon)`` (arrays), from
    one segment's ``poses`` (:func:`segment_poses`), each among the poses turned less than
    :data:`MAX_TURN_DEG` from its ``along_deg`` (array or None: every pose; module docstring)."""
    lat = np.atleast_1d(np.asarray(lat, dtype=np.float64))
    lon = np.atleast_1d(np.asarray(lon, dtype=np.float64))
    along = np.full(len(lat), np.nan) if along_deg is None else np.asarray(along_deg, np.float64)
    if poses.empty:
        raise ValueError("road_at: no camera poses")
    lat0 = float(poses["camera_lat"].iloc[0])
    lon0 = float(poses["camera_lon"].iloc[0])
    cam_lat = poses["camera_lat"].to_numpy(np.float64)
    pe, pn = local_en(lat0, lon0, cam_lat, poses["camera_lon"].to_numpy(np.float64))
    pe, pn = np.asarray(pe, np.float64), np.asarray(pn, np.float64)
    h_deg = poses["camera_heading"].to_numpy(np.float64)
    h = np.radians(h_deg)
    se, sn = (np.atleast_1d(np.asarray(v, np.float64)) for v in local_en(lat0, lon0, lat, lon))
    heading = np.full(len(lat), np.nan)
    left = np.full(len(lat), np.nan)
    for i in range(len(lat)):
        if not (np.isfinite(se[i]) and np.isfinite(sn[i])):
            continue
        de, dn = se[i] - pe, sn[i] - pn
        dist = np.hypot(de, dn)
        if np.isfinite(along[i]):
            turned = np.abs(angle_diff_deg(h_deg, along[i]))
            dist = np.where(turned < MAX_TURN_DEG, dist, np.inf)
        near = np.argsort(dist, kind="stable")[: max(1, int(k))]
        near = near[np.isfinite(dist[near])]
        if not len(near):
            continue  # no pose driving this sign's way
        w = 1.0 / (1.0 + dist[near])
        w = w / w.sum()
        hh = h[near]
        heading[i] = np.degrees(np.arctan2(w @ np.sin(hh), w @ np.cos(hh))) % 360.0
        left[i] = float(w @ (-de[near] * np.cos(hh) + dn[near] * np.sin(hh)))
    return heading, left
