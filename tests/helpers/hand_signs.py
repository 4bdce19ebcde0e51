"""Signs tables built by hand for the evaluation and change-detection tests: positions in metres
east/north of one point on the Haversine sphere, so distances come back as written."""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.geo import HAVERSINE_R

LAT0, LON0 = 44.1679, -73.2520


def at(east: float, north: float) -> tuple[float, float]:
    """Metres on the Haversine sphere, so that distances come back as written (to ~1e-9)."""
    lat = LAT0 + np.degrees(north / HAVERSINE_R)
    lon = LON0 + np.degrees(east / (HAVERSINE_R * np.cos(np.radians(LAT0))))
    return float(lat), float(lon)


def build_signs(items) -> pd.DataFrame:
    """``items``: (sign_id, segment, label, east, north)."""
    rows = []
    for sign_id, segment, label, east, north in items:
        lat, lon = at(east, north)
        rows.append(
            {
                "sign_id": sign_id,
                "segment": segment,
                "label": label,
                "lat": lat,
                "lon": lon,
                "score": 0.9,
                "n_detections": 3,
                "first_frame": 0,
                "last_frame": 2,
                "method": "weighted",
            }
        )
    df = pd.DataFrame(
        rows,
        columns=[
            "sign_id",
            "segment",
            "label",
            "lat",
            "lon",
            "score",
            "n_detections",
            "first_frame",
            "last_frame",
            "method",
        ],
    )
    return df.astype(
        {
            "sign_id": np.int64,
            "score": np.float32,
            "n_detections": np.int32,
            "first_frame": np.int32,
            "last_frame": np.int32,
        }
    )
