"""Geodesy: camera-frame offsets to WGS84 positions and back, distances and bearings.

Conventions (docs/formats.md): positions are WGS84 degrees (float64, never rounded); headings are
degrees clockwise from true north; an object's camera-frame offset is ``forward_m`` along the
heading and ``left_m`` perpendicular to it, positive to the left.

Two transforms are kept, selectable by name (:data:`TRANSFORMS`):

``spherical``
    The paper's formula (Methods, GPS RetinaNet, eqs. 1-6) with R = 6378137 m and
    X_o = forward_m, Y_o = left_m::

        X_r = X_o cos(theta) + Y_o sin(theta)      # metres north
        Y_r = X_o sin(theta) - Y_o cos(theta)      # metres east
        P_lat = C_lat + X_r / R * 180 / pi
        P_lon = C_lon + Y_r / (R cos(C_lat)) * 180 / pi

    Check: heading 0, forward 10 m gives X_r = 10 (north); left 10 m gives Y_r = -10 (west).
    The rotation matrix [[c, s], [s, -c]] is its own inverse, so the inverse is exact.

``geodesic``
    The same offset walked along the WGS84 ellipsoid with pyproj's ``Geod`` (Karney's
    algorithm): azimuth ``heading - atan2(left, forward)``, distance ``hypot(forward, left)``.

Their disagreement grows with distance (the spherical one uses the equatorial radius for the
meridian and ignores the ellipsoid's flattening); ``docs/geodesy.md`` gives the measured figure.

Reported distances use Haversine with R = 6,371,000 m, as the paper's Results do.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pyproj import Geod

from signhunter.errors import unknown_name

WGS84_A = 6378137.0  # equatorial radius: the R of the paper's transform (eqs. 3-4)
HAVERSINE_R = 6371000.0  # mean radius: the R of the paper's Haversine (Results)

_GEOD = Geod(ellps="WGS84")  # immutable; building it per call would cost more than the call


def _arrays(*values):
    return np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in values))


def spherical_forward(cam_lat, cam_lon, heading_deg, forward_m, left_m):
    """Offset to position with the paper's spherical formula; returns ``(lat, lon)`` arrays."""
    cam_lat, cam_lon, heading, fwd, left = _arrays(cam_lat, cam_lon, heading_deg, forward_m, left_m)
    th = np.radians(heading)
    c, s = np.cos(th), np.sin(th)
    north = fwd * c + left * s  # X_r, eq. 1
    east = fwd * s - left * c  # Y_r, eq. 2
    lat = cam_lat + np.degrees(north / WGS84_A)  # eqs. 3, 5
    lon = cam_lon + np.degrees(east / (WGS84_A * np.cos(np.radians(cam_lat))))  # eqs. 4, 6
    return lat, lon


def spherical_inverse(cam_lat, cam_lon, heading_deg, lat, lon):
    """Exact inverse of :func:`spherical_forward`; returns ``(forward_m, left_m)`` arrays."""
    cam_lat, cam_lon, heading, lat, lon = _arrays(cam_lat, cam_lon, heading_deg, lat, lon)
    north = np.radians(lat - cam_lat) * WGS84_A
    dlon = (lon - cam_lon + 180.0) % 360.0 - 180.0  # across the antimeridian too
    east = np.radians(dlon) * WGS84_A * np.cos(np.radians(cam_lat))
    th = np.radians(heading)
    c, s = np.cos(th), np.sin(th)
    return north * c + east * s, north * s - east * c


def geodesic_forward(cam_lat, cam_lon, heading_deg, forward_m, left_m):
    """Offset to position along the WGS84 ellipsoid (pyproj); returns ``(lat, lon)`` arrays."""
    cam_lat, cam_lon, heading, fwd, left = _arrays(cam_lat, cam_lon, heading_deg, forward_m, left_m)
    azimuth = heading - np.degrees(np.arctan2(left, fwd))
    dist = np.hypot(fwd, left)
    lon, lat, _ = _GEOD.fwd(cam_lon.ravel(), cam_lat.ravel(), azimuth.ravel(), dist.ravel())
    return np.asarray(lat).reshape(cam_lat.shape), np.asarray(lon).reshape(cam_lat.shape)


def geodesic_inverse(cam_lat, cam_lon, heading_deg, lat, lon):
    """Exact inverse of :func:`geodesic_forward`; returns ``(forward_m, left_m)`` arrays."""
    cam_lat, cam_lon, heading, lat, lon = _arrays(cam_lat, cam_lon, heading_deg, lat, lon)
    az, _, dist = _GEOD.inv(cam_lon.ravel(), cam_lat.ravel(), lon.ravel(), lat.ravel())
    rel = np.radians(np.asarray(az).reshape(cam_lat.shape) - heading)
    dist = np.asarray(dist).reshape(cam_lat.shape)
    return dist * np.cos(rel), -dist * np.sin(rel)


@dataclass(frozen=True)
class Transform:
    """A named pair of offset-to-position and position-to-offset functions."""

    name: str
    forward: Callable
    inverse: Callable


TRANSFORMS: dict[str, Transform] = {
    "spherical": Transform("spherical", spherical_forward, spherical_inverse),
    "geodesic": Transform("geodesic", geodesic_forward, geodesic_inverse),
}


def get_transform(name: str) -> Transform:
    """The transform called ``name``; an unknown name raises 'expected one of ...'."""
    try:
        return TRANSFORMS[name]
    except KeyError:
        raise unknown_name("transform", name, TRANSFORMS) from None


def offset_to_position(cam_lat, cam_lon, heading_deg, forward_m, left_m, method="spherical"):
    """Camera pose plus camera-frame offset to WGS84 ``(lat, lon)``, by transform name."""
    return get_transform(method).forward(cam_lat, cam_lon, heading_deg, forward_m, left_m)


def position_to_offset(cam_lat, cam_lon, heading_deg, lat, lon, method="spherical"):
    """Camera pose plus WGS84 position to ``(forward_m, left_m)``, by transform name."""
    return get_transform(method).inverse(cam_lat, cam_lon, heading_deg, lat, lon)


CAMERA_POSE = ("camera_lat", "camera_lon", "camera_heading")  # a table's camera pose columns


def float_columns(rows, *names: str) -> list[np.ndarray]:
    """The columns ``names`` of a table as float64 arrays, in that order (e.g. a row's camera
    pose and position for :func:`position_to_offset`: ``*CAMERA_POSE, "lat", "lon"``)."""
    return [rows[c].to_numpy(np.float64) for c in names]


def haversine_m(lat1, lon1, lat2, lon2):
    """Great-circle distance in metres, R = 6,371,000 m (the paper's Results)."""
    lat1, lon1, lat2, lon2 = (np.radians(v) for v in _arrays(lat1, lon1, lat2, lon2))
    a = (
        np.sin((lat2 - lat1) / 2) ** 2
        + np.cos(lat1) * np.cos(lat2) * np.sin((lon2 - lon1) / 2) ** 2
    )
    return 2 * HAVERSINE_R * np.arctan2(np.sqrt(a), np.sqrt(np.clip(1 - a, 0.0, None)))


def shifted(lat, lon, east_m, north_m):
    """``(lat, lon)`` moved by metres east and north on the Haversine sphere (a survey offset:
    small against the Earth, so the local scale of the start point serves)."""
    lat = np.asarray(lat, dtype=np.float64)
    east = np.degrees(east_m / (HAVERSINE_R * np.cos(np.radians(lat))))
    return lat + np.degrees(north_m / HAVERSINE_R), np.asarray(lon, dtype=np.float64) + east


def bearing_deg(lat1, lon1, lat2, lon2):
    """Initial great-circle bearing from point 1 to point 2: degrees from north, [0, 360)."""
    lat1, lon1, lat2, lon2 = (np.radians(v) for v in _arrays(lat1, lon1, lat2, lon2))
    dlon = lon2 - lon1
    y = np.sin(dlon) * np.cos(lat2)
    x = np.cos(lat1) * np.sin(lat2) - np.sin(lat1) * np.cos(lat2) * np.cos(dlon)
    return np.degrees(np.arctan2(y, x)) % 360.0


def angle_diff_deg(a, b):
    """Signed smallest difference ``a - b`` of two headings, in (-180, 180]."""
    d = (np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)) % 360.0
    return np.where(d > 180.0, d - 360.0, d)


def _radii(lat0):
    """Meridional and prime-vertical radii of curvature of WGS84 at ``lat0`` (degrees)."""
    e2 = 6.69437999014e-3  # first eccentricity squared of WGS84
    s2 = np.sin(np.radians(lat0)) ** 2
    w = np.sqrt(1.0 - e2 * s2)
    return WGS84_A * (1.0 - e2) / w**3, WGS84_A / w


def local_en(lat0, lon0, lat, lon):
    """Metres east and north of ``(lat, lon)`` from a reference point, on a local tangent plane.

    Scales by WGS84's radii of curvature at the reference latitude, so it agrees with the
    geodesic to millimetres over a road segment (a few km). Used where algorithms need a flat
    frame (triangulation, clustering, features); never for reported distances (Haversine).
    """
    lat0, lon0, lat, lon = _arrays(lat0, lon0, lat, lon)
    m, n = _radii(lat0)
    north = np.radians(lat - lat0) * m
    east = np.radians((lon - lon0 + 180.0) % 360.0 - 180.0) * n * np.cos(np.radians(lat0))
    return east, north


def local_en_inverse(lat0, lon0, east, north):
    """Inverse of :func:`local_en`: metres east/north of a reference point to ``(lat, lon)``."""
    lat0, lon0, east, north = _arrays(lat0, lon0, east, north)
    m, n = _radii(lat0)
    lat = lat0 + np.degrees(north / m)
    lon = lon0 + np.degrees(east / (n * np.cos(np.radians(lat0))))
    return lat, lon
