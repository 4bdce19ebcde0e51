"""Signs and annotations built by hand, positions in metres east/north of one point."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hand_signs import LAT0, LON0, at, build_signs

from signhunter.schema import ANNOTATIONS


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
