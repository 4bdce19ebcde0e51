"""Signs and annotations built by hand, positions in metres east/north of one point."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from signhunter.geo import HAVERSINE_R
from signhunter.schema import ANNOTATIONS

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


def build_annotations(items, frames_per_sign: int = 2) -> pd.DataFrame:
    """``items``: (sign_id, segment, label, east, north); each sign annotated in a few frames."""
    rows = []
    for k, (sign_id, segment, label, east, north) in enumerate(items):
        lat, lon = at(east, north)
        for f in range(frames_per_sign):
            rows.append(
                {
                    "segment": segment,
                    "image": f"JPEGImages/{k:03d}{f}.jpg",
                    "frame": k + f,
                    "camera_lat": LAT0,
                    "camera_lon": LON0,
                    "camera_heading": 0.0,
                    "width": 1920,
                    "height": 1080,
                    "sign_id": sign_id,
                    "label": label,
                    "x1": 10.0,
                    "y1": 10.0,
                    "x2": 30.0,
                    "y2": 30.0,
                    "lat": lat,
                    "lon": lon,
                    "side": "right",
                    "assembly": False,
                }
            )
    cols = ANNOTATIONS.names
    return pd.DataFrame(rows, columns=cols).astype(
        {
            "frame": np.int32,
            "width": np.int32,
            "height": np.int32,
            "assembly": bool,
            "camera_heading": np.float32,
        }
    )


@pytest.fixture
def signs():
    return build_signs


@pytest.fixture
def annotations():
    return build_annotations
