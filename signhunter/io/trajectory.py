"""Headings from a camera trajectory, for frames whose source gives none.

:func:`fill_headings` gives the rows of a segment without a heading the bearing of the path
through them; :func:`normalise_heading` puts any heading in [0, 360).

A geotagged photo folder usually has no GPSImgDirection, so the heading of each frame is the
bearing of the path through it: the central difference between its neighbours. At about one
frame per second a parked or queuing car records several frames at one spot, where the bearing
between GPS fixes centimetres apart is noise; such a stationary frame takes the bearing from the
nearest frames before and after it where the camera had moved at least ``min_move_m``.
"""

from __future__ import annotations

import math

import numpy as np

from signhunter.geo import bearing_deg, haversine_m
from signhunter.io.problems import SKIPS_FRAME, Problem

MIN_MOVE_M = 1.0  # below this, two fixes are the same place as far as a bearing can tell


def headings_from_track(lat, lon, min_move_m: float = MIN_MOVE_M) -> np.ndarray:
    """Heading (degrees clockwise from north, [0, 360)) of each point of an ordered track.

    ``lat``/``lon``: positions in frame order (finite). For point ``i`` the reference points are
    the nearest earlier ``j`` and later ``k`` at least ``min_move_m`` away from it; the heading
    is the bearing ``j -> k`` (central difference), or ``j -> i`` / ``i -> k`` at the ends of the
    track. NaN where no point of the track is that far from ``i`` (the camera never moved).
    """
    lat = np.asarray(lat, dtype=np.float64)
    lon = np.asarray(lon, dtype=np.float64)
    n = len(lat)
    out = np.full(n, np.nan)
    for i in range(n):
        j = _nearest_moved(lat, lon, i, range(i - 1, -1, -1), min_move_m)
        k = _nearest_moved(lat, lon, i, range(i + 1, n), min_move_m)
        if (
            j is not None
            and k is not None
            and haversine_m(lat[j], lon[j], lat[k], lon[k]) >= min_move_m
        ):
            out[i] = bearing_deg(lat[j], lon[j], lat[k], lon[k])
        elif k is not None:
            out[i] = bearing_deg(lat[i], lon[i], lat[k], lon[k])
        elif j is not None:
            out[i] = bearing_deg(lat[j], lon[j], lat[i], lon[i])
    return out


def _nearest_moved(lat, lon, i, candidates, min_move_m) -> int | None:
    for j in candidates:
        if haversine_m(lat[i], lon[i], lat[j], lon[j]) >= min_move_m:
            return j
    return None


def normalise_heading(value: float) -> float:
    """A heading in degrees to [0, 360), exactly representable as the table's float32.

    ``x % 360`` of a value just below 360 can round up to 360.0 in float32; that is 0.
    """
    h = float(np.float32(float(value) % 360.0))
    return 0.0 if h >= 360.0 else h


def fill_headings(rows: list[dict], problems: list[Problem]) -> list[dict]:
    """Give rows whose ``camera_heading`` is None the bearing of the trajectory through them.

    The trajectory is every row (in frame order). A row whose heading cannot be derived (the
    camera never moved 1 m) is dropped with a "stationary" problem. Returns the kept rows (the
    same dict objects). ``_path`` (or ``_xml``) names the file in a problem.
    """
    missing = [i for i, r in enumerate(rows) if r["camera_heading"] is None]
    if not missing:
        return rows
    derived = headings_from_track([r["camera_lat"] for r in rows], [r["camera_lon"] for r in rows])
    out = []
    for i, r in enumerate(rows):
        if r["camera_heading"] is None:
            path = r.get("_xml") or r.get("_path") or r["image"]
            if not math.isfinite(derived[i]):
                problems.append(
                    Problem(
                        path,
                        "no heading, and the camera did not move 1 m "
                        "in this segment to derive one; frame skipped",
                        "stationary",
                        SKIPS_FRAME,
                    )
                )
                continue
            r["camera_heading"] = normalise_heading(derived[i])
            if r.get("_xml"):
                problems.append(
                    Problem(path, "no <Cam_DOM>; heading taken from the trajectory", "no-heading")
                )
        out.append(r)
    return out
