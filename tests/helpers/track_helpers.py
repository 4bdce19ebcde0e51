"""Hand-built detections for the tracker's tests."""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.geo import local_en_inverse

LAT0, LON0 = 44.0, -73.0


def det_row(
    det_id,
    frame,
    cam_north,
    east,
    north,
    label="R1-1",
    box=(100, 100, 120, 120),
    segment="s",
    heading=0.0,
):
    """One detection: camera at ``cam_north`` metres north of the origin heading ``heading``;
    the sign at (east, north) metres from the origin."""
    cam_lat, cam_lon = local_en_inverse(LAT0, LON0, 0.0, cam_north)
    lat, lon = local_en_inverse(LAT0, LON0, east, north)
    return dict(
        detection_id=det_id,
        segment=segment,
        image=f"JPEGImages/{frame:06d}.jpg",
        frame=frame,
        camera_lat=float(cam_lat),
        camera_lon=float(cam_lon),
        camera_heading=heading,
        x1=box[0],
        y1=box[1],
        x2=box[2],
        y2=box[3],
        label=label,
        score=0.9,
        forward_m=float(north - cam_north),
        left_m=float(-east),
        lat=float(lat),
        lon=float(lon),
    )


def frame_table(rows) -> pd.DataFrame:
    df = pd.DataFrame(rows)
    df["detection_id"] = df["detection_id"].astype(np.int64)
    df["frame"] = df["frame"].astype(np.int32)
    for c in ("camera_heading", "x1", "y1", "x2", "y2", "score", "forward_m", "left_m"):
        df[c] = df[c].astype(np.float32)
    return df


def two_signs(frames=(0, 1, 2), spacing=8.0):
    """Sign A (R1-1) 5 m right at 40 m north, sign B (W1-1) 6 m left at 60 m north; the camera
    drives north ``spacing`` metres per frame; A has the lower detection_id in every frame."""
    rows = []
    for f in frames:
        cam = f * spacing
        rows.append(
            det_row(2 * f, f, cam, 5.0, 40.0, "R1-1", (300 + 20 * f, 100, 320 + 25 * f, 120))
        )
        rows.append(
            det_row(2 * f + 1, f, cam, -6.0, 60.0, "W1-1", (100 - 10 * f, 100, 110 - 10 * f, 110))
        )
    return frame_table(rows)
