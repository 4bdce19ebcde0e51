"""Whether the other survey saw a sign it did not map: its detections at the sign's place.

A sign is ``removed`` when the new survey mapped nothing that pairs with it. But a survey maps
a sign only when its track passes the sign filter and its label and place agree: a sign seen
in one frame or two, read with a neighbouring code, or whose track was split, is in that
survey's *detections* and not in its map. Where the other survey's detections hold at least
``min_frames`` frames with a detection of a look-alike label (one MUTCD series, and one shape
and colours where the sign catalogue knows both codes: :func:`look_alike`) within ``radius_m``
of its place (after the road's survey offset), the sign was seen again and
is ``unconfirmed``: neither removed (or added) nor paired. Like ``unsurveyed`` it makes no claim
(docs/changes.md, "Seen again").
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.condense.stitch import look_alike
from signhunter.geo import haversine_m

DETECTION_COLUMNS = ("segment", "frame", "label", "lat", "lon")


def sightings_of(detections: pd.DataFrame) -> pd.DataFrame:
    """The columns :func:`seen_again` needs, rows with a position only, and each label's
    look (:func:`look_alike`)."""
    out = detections[list(DETECTION_COLUMNS)].dropna(subset=["lat", "lon"]).copy()
    out["look"] = [look_alike(x) for x in out["label"].astype(str)]
    return out.reset_index(drop=True)


def seen_again(
    lat: np.ndarray,
    lon: np.ndarray,
    labels,
    sightings: pd.DataFrame,
    radius_m: float,
    min_frames: int,
) -> np.ndarray:
    """Per place: whether ``sightings`` (:func:`sightings_of`, one road's) hold detections of
    a label alike the place's within ``radius_m`` in at least ``min_frames`` distinct frames."""
    lat, lon = np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)
    out = np.zeros(len(lat), dtype=bool)
    if not len(lat) or sightings.empty or radius_m <= 0:
        return out
    s_lat = sightings["lat"].to_numpy(np.float64)
    s_lon = sightings["lon"].to_numpy(np.float64)
    looks = sightings["look"].tolist()
    frames = sightings["frame"].to_numpy(np.int64)
    for i, label in enumerate(labels):
        mine = look_alike(str(label))
        alike = np.fromiter((k == mine for k in looks), dtype=bool, count=len(looks))
        near = (haversine_m(s_lat, s_lon, lat[i], lon[i]) <= radius_m) & alike
        out[i] = len(np.unique(frames[near])) >= min_frames
    return out
