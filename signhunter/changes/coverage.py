"""Whether a survey could have seen a place: the camera poses of its frames.

A sign that one survey has and the other lacks is a change only where the other survey's
camera passed it. ``synth --years`` drives each year from a slightly different start for a
slightly different length, and a real survey may stop short or take another turn: a sign
beyond the end of a drive is not removed, it was not surveyed. A place is *covered* by a survey
when one of its frames has it ahead of the camera, between :data:`MIN_AHEAD_M` and
``ahead_m`` metres along the heading and inside the horizontal field of view
(:data:`HALF_FOV_DEG` either side: the synthetic camera's 65 degrees). The frames are those
of the survey's ``cameras.parquet`` (every frame, which ``run`` writes beside its detections)
or, without it, of its detections table (only the frames with a detection: a stretch where
nothing was detected is a gap in the path, and a sign removed there, the only one in view,
would look unsurveyed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.geo import HAVERSINE_R

CAMERAS_FILE = "cameras.parquet"  # every frame's camera pose: signhunter.pipeline writes it
MIN_AHEAD_M = 5.0  # nearer than this, a sign leaves the frame (annotate.py's 5 m)
HALF_FOV_DEG = 32.5


def cameras_of(detections: pd.DataFrame) -> pd.DataFrame:
    """One row per frame with a pose: ``segment, camera_lat, camera_lon, camera_heading``."""
    cols = ["segment", "frame", "camera_lat", "camera_lon", "camera_heading"]
    cams = detections[cols].dropna().drop_duplicates(["segment", "frame"])
    return cams.drop(columns="frame").reset_index(drop=True)


def detections_in(folder: Path) -> pd.DataFrame | None:
    """What a run folder saw, for the evidence test (:mod:`signhunter.changes.evidence`): its
    ``sightings.parquet`` (every box down to the sightings threshold, which ``run`` writes)
    where it has one from the pass its ``detections.parquet`` came from (the same model and
    segments in both tables' metadata: detections made again by hand beside an older run's
    sightings are not described by them), else its ``detections.parquet`` (the boxes at the
    detection cut), else None."""
    from signhunter.detect.sightings import SIGHTINGS_FILE
    from signhunter.tables import read_table

    folder = Path(folder)
    dets_path, seen_path = folder / "detections.parquet", folder / SIGHTINGS_FILE
    if seen_path.is_file():
        seen = read_table(seen_path, "detections")
        if not dets_path.is_file() or _one_pass(seen, dets_path):
            return seen
    return read_table(dets_path, "detections") if dets_path.is_file() else None


def _one_pass(sightings: pd.DataFrame, detections: Path) -> bool:
    """Whether a sightings table and the detections file beside it say they come of one model
    over one set of segments (the file's metadata only is read; an unreadable one: no)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from signhunter.tables import read_metadata_from_schema

    try:
        theirs = read_metadata_from_schema(pq.read_schema(detections))
    except (pa.ArrowInvalid, OSError):
        return False
    mine = sightings.attrs.get("signhunter", {}) or {}
    return all(mine.get(k) == theirs.get(k) for k in ("model_sha256", "segments"))


def cameras_in(folder: Path, detections: pd.DataFrame | None = None) -> pd.DataFrame | None:
    """The camera path of the survey whose run folder is ``folder``: its ``cameras.parquet``
    (every frame) where it has one, else the frames of ``detections``; None without either."""
    from signhunter.tables import read_table

    path = Path(folder) / CAMERAS_FILE
    if path.is_file():
        return cameras_of(read_table(path, "frames"))
    return None if detections is None else cameras_of(detections)


def surveys_in(old_folder: Path, new_folder: Path) -> dict:
    """What two run folders tell :func:`~signhunter.changes.stage.detect_changes` beyond their
    signs: ``old_cameras``, ``new_cameras`` (:func:`cameras_in`) and ``old_detections``,
    ``new_detections`` (:func:`detections_in`), as its keyword arguments."""
    out = {}
    for side, folder in (("old", old_folder), ("new", new_folder)):
        detections = detections_in(folder)
        out[f"{side}_cameras"] = cameras_in(folder, detections)
        out[f"{side}_detections"] = detections
    return out


def camera_frame(lat, lon, cam_lat, cam_lon, heading_deg):
    """``east, north, forward, side``: (places x cameras) metres from each camera to each place
    (``lat``, ``lon``; the cameras' positions and headings as arrays) on the Haversine sphere at
    the camera's own scale, ``forward`` along its heading and ``side`` to its right."""
    lat, lon = np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)
    c_lat = np.asarray(cam_lat, dtype=np.float64)[None, :]
    c_lon = np.asarray(cam_lon, dtype=np.float64)[None, :]
    h = np.radians(np.asarray(heading_deg, dtype=np.float64))[None, :]
    north = np.radians(lat[:, None] - c_lat) * HAVERSINE_R
    east = np.radians(lon[:, None] - c_lon) * HAVERSINE_R * np.cos(np.radians(c_lat))
    forward = east * np.sin(h) + north * np.cos(h)
    side = east * np.cos(h) - north * np.sin(h)
    return east, north, forward, side


def covered(lat: np.ndarray, lon: np.ndarray, cameras: pd.DataFrame, ahead_m: float) -> np.ndarray:
    """Per place (``lat``, ``lon`` arrays): whether any camera of ``cameras`` had it in view."""
    lat, lon = np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)
    if not len(lat) or cameras.empty:
        return np.zeros(len(lat), dtype=bool)
    _, _, forward, side = camera_frame(
        lat, lon, cameras["camera_lat"], cameras["camera_lon"], cameras["camera_heading"]
    )
    seen = (forward >= MIN_AHEAD_M) & (forward <= ahead_m)
    seen &= np.abs(side) <= forward * np.tan(np.radians(HALF_FOV_DEG))
    return seen.any(axis=1)
