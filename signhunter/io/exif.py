"""Folders of geotagged JPEGs (phones, dashcams, Mapillary-style cameras): EXIF GPS per photo.

Position from the GPS IFD (``GPSLatitude``/``GPSLatitudeRef``, ``GPSLongitude``/
``GPSLongitudeRef``), heading from ``GPSImgDirection`` when present (``GPSImgDirectionRef``
``T`` true north, ``M`` magnetic: used as it is, since the declination is unknown here, and
reported), else the bearing of the trajectory through the frame (:mod:`.trajectory`).

Frames are ordered by ``DateTimeOriginal`` (+ ``SubSecTimeOriginal``) when every photo has
it, else by the natural sort of file names; ``frame`` is the index in that order over every
photo, so a bad photo leaves a gap. Such a folder has no annotations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from datetime import datetime
from pathlib import Path

import pandas as pd

from signhunter.errors import InputError
from signhunter.io.boxsets import NO_HEADING
from signhunter.io.images import JPEG_SUFFIXES, checked_image, is_image_name
from signhunter.io.naming import natural_key
from signhunter.io.problems import SKIPS_FRAME, SKIPS_NOTHING, Problem, corrupt_frame
from signhunter.io.rows import annotations_frame, frames_frame
from signhunter.io.trajectory import fill_headings, normalise_heading

GPS_IFD = 0x8825
EXIF_IFD = 0x8769
# GPS IFD tags (EXIF 2.32, section 4.6.6)
GPS_LATITUDE_REF, GPS_LATITUDE, GPS_LONGITUDE_REF, GPS_LONGITUDE = 1, 2, 3, 4
GPS_STATUS, GPS_IMG_DIRECTION_REF, GPS_IMG_DIRECTION = 9, 16, 17
# Exif IFD tags
DATETIME_ORIGINAL, SUBSEC_TIME_ORIGINAL = 36867, 37521
# the lens (signhunter.detect.camera turns them into a focal length in pixels)
FOCAL_LENGTH, FOCAL_LENGTH_35MM = 37386, 41989  # mm; mm of a 36 x 24 mm film frame
FOCAL_PLANE_X_RESOLUTION, FOCAL_PLANE_RESOLUTION_UNIT = 41486, 41488  # pixels per unit
PIXEL_X_DIMENSION = 40962  # the width the focal-plane resolution refers to
# FocalPlaneResolutionUnit: 2 inch (the default), 3 centimetre; 4 mm and 5 um are in use too
PLANE_UNIT_MM = {1: 25.4, 2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}


@dataclass(frozen=True)
class ExifInfo:
    """What one photo's header tells: size, GPS position (None when absent), heading, time."""

    width: int
    height: int
    lat: float | None
    lon: float | None
    direction: float | None  # GPSImgDirection in degrees, None when absent or unusable
    direction_ref: str  # "T", "M" or "" (absent: true north is assumed, as EXIF says)
    taken: tuple | None  # (datetime, fraction of a second) from DateTimeOriginal, or None
    problems: tuple[Problem, ...] = ()
    gps_problem: Problem | None = None  # why lat/lon are None


def _ratio(value) -> float:
    """An EXIF rational (Pillow's IFDRational, a tuple, or a number) as a float; NaN for x/0."""
    if isinstance(value, tuple) and len(value) == 2:
        num, den = value
        return float(num) / float(den) if float(den) else math.nan
    return float(value)


def _dms(value) -> float:
    """Degrees from EXIF degrees/minutes/seconds (1 to 3 rationals)."""
    parts = value if isinstance(value, (tuple, list)) else (value,)
    if not 1 <= len(parts) <= 3:
        raise ValueError(f"{len(parts)} components")
    return sum(_ratio(p) / 60.0**k for k, p in enumerate(parts))


def _ref(value) -> str:
    if isinstance(value, bytes):
        value = value.decode("ascii", "replace")
    return str(value or "").strip("\x00 ").upper()


def _taken(exif_ifd) -> tuple | None:
    raw = exif_ifd.get(DATETIME_ORIGINAL)
    if not raw:
        return None
    try:
        when = datetime.strptime(str(raw).strip("\x00 "), "%Y:%m:%d %H:%M:%S")
    except ValueError:
        return None
    sub = str(exif_ifd.get(SUBSEC_TIME_ORIGINAL) or "").strip("\x00 ")
    frac = float("0." + sub) if sub.isdigit() else 0.0
    return when, frac


def read_exif_info(path: str | Path) -> ExifInfo:
    """Read size, GPS position, GPSImgDirection and capture time from a photo's header.

    Raises InputError when the file is missing or not a readable image. A photo without a
    usable GPS position comes back with ``lat``/``lon`` None and ``gps_problem`` saying why.
    """
    from signhunter.io.images import open_header

    path = Path(path)
    name = str(path)
    if not path.exists():
        raise InputError("image not found", path)
    with open_header(path, path) as im:  # the pixel cap, from the header alone
        width, height = im.size
        try:
            exif = im.getexif()
            gps = exif.get_ifd(GPS_IFD)
            exif_ifd = exif.get_ifd(EXIF_IFD)
        except (OSError, ValueError, SyntaxError) as err:
            raise InputError(f"cannot read the EXIF header ({err})", path) from None

    problems: list[Problem] = []
    lat = lon = None
    gps_problem = None
    if GPS_LATITUDE not in gps or GPS_LONGITUDE not in gps:
        gps_problem = Problem(name, "no GPS position in EXIF; frame skipped", "no-gps", SKIPS_FRAME)
    elif _ref(gps.get(GPS_STATUS)) == "V":
        gps_problem = Problem(
            name, "EXIF GPSStatus is V (void: no fix); frame skipped", "no-gps", SKIPS_FRAME
        )
    else:
        try:
            lat, lon = _dms(gps[GPS_LATITUDE]), _dms(gps[GPS_LONGITUDE])
        except (TypeError, ValueError, ZeroDivisionError) as err:
            gps_problem = Problem(
                name,
                f"unreadable EXIF GPS position ({err}); frame skipped",
                "bad-coordinate",
                SKIPS_FRAME,
            )
        else:
            lat_ref, lon_ref = _ref(gps.get(GPS_LATITUDE_REF)), _ref(gps.get(GPS_LONGITUDE_REF))
            if lat_ref == "S":
                lat = -lat
            if lon_ref == "W":
                lon = -lon
            if lat_ref not in ("N", "S") or lon_ref not in ("E", "W"):
                problems.append(
                    Problem(
                        name,
                        f"GPS reference {lat_ref or '?'}/{lon_ref or '?'} "
                        "is not N/S and E/W; read as north and east",
                        "bad-coordinate",
                    )
                )
            if not (math.isfinite(lat) and math.isfinite(lon)):
                gps_problem = Problem(
                    name,
                    "EXIF GPS position is NaN (a zero denominator); frame skipped",
                    "bad-coordinate",
                    SKIPS_FRAME,
                )
            elif abs(lat) > 90.0 or abs(lon) > 180.0:
                gps_problem = Problem(
                    name,
                    f"EXIF GPS position {lat}, {lon} out of range; frame skipped",
                    "bad-coordinate",
                    SKIPS_FRAME,
                )
            elif lat == 0.0 and lon == 0.0:
                gps_problem = Problem(
                    name, "EXIF GPS position is 0, 0 (no fix); frame skipped", "no-gps", SKIPS_FRAME
                )
    if gps_problem is not None:
        lat = lon = None

    direction = None
    direction_ref = _ref(gps.get(GPS_IMG_DIRECTION_REF))
    if GPS_IMG_DIRECTION in gps:
        try:
            d = _ratio(gps[GPS_IMG_DIRECTION])
        except (TypeError, ValueError):
            d = math.nan
        if math.isfinite(d) and -360.0 <= d <= 360.0:
            direction = normalise_heading(d)
        else:
            problems.append(
                Problem(
                    name,
                    f"GPSImgDirection {gps[GPS_IMG_DIRECTION]!r} is not a "
                    "heading; taken from the trajectory",
                    "bad-coordinate",
                )
            )
    return ExifInfo(
        width=int(width),
        height=int(height),
        lat=lat,
        lon=lon,
        direction=direction,
        direction_ref=direction_ref,
        taken=_taken(exif_ifd),
        problems=tuple(problems),
        gps_problem=gps_problem,
    )


@dataclass(frozen=True)
class ExifLens:
    """A photo's lens tags (None where absent or unusable): ``focal_35mm`` (mm, the
    FocalLengthIn35mmFilm), ``focal_mm`` (FocalLength), ``plane_px_per_mm`` (the
    FocalPlaneXResolution in pixels per mm) and ``plane_width_px`` (PixelXDimension: the image
    width that resolution counts in; None: the photo's own)."""

    width: int
    height: int
    focal_35mm: float | None = None
    focal_mm: float | None = None
    plane_px_per_mm: float | None = None
    plane_width_px: int | None = None


def _positive(value) -> float | None:
    try:
        v = _ratio(value)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    return v if math.isfinite(v) and v > 0 else None


def read_exif_lens(path: str | Path) -> ExifLens:
    """The lens tags of a photo's header; InputError for a missing or unreadable image."""
    from signhunter.io.images import open_header

    path = Path(path)
    if not path.exists():
        raise InputError("image not found", path)
    with open_header(path, path) as im:
        width, height = im.size
        try:
            tags = im.getexif().get_ifd(EXIF_IFD)
        except (OSError, ValueError, SyntaxError) as err:
            raise InputError(f"cannot read the EXIF header ({err})", path) from None
    res = _positive(tags.get(FOCAL_PLANE_X_RESOLUTION))
    unit = tags.get(FOCAL_PLANE_RESOLUTION_UNIT, 2)
    unit_mm = PLANE_UNIT_MM.get(int(unit) if isinstance(unit, int) else 2)
    plane_w = tags.get(PIXEL_X_DIMENSION)
    return ExifLens(
        width=int(width),
        height=int(height),
        focal_35mm=_positive(tags.get(FOCAL_LENGTH_35MM)),
        focal_mm=_positive(tags.get(FOCAL_LENGTH)),
        plane_px_per_mm=None if res is None or unit_mm is None else res / unit_mm,
        plane_width_px=int(plane_w) if isinstance(plane_w, int) and plane_w > 0 else None,
    )


def list_photos(folder: Path) -> list[Path]:
    """The ``*.jpg``/``*.jpeg`` files directly in ``folder`` (any case), natural-sorted."""
    files = [p for p in folder.iterdir() if p.is_file() and is_image_name(p.name, JPEG_SUFFIXES)]
    return sorted(files, key=lambda p: natural_key(p.name))


def read_exif_segment(
    root: str | Path, name: str, verify_images: bool = False, keep_unplaced: bool = False
) -> tuple[pd.DataFrame, pd.DataFrame, list[Problem]]:
    """Read a folder of geotagged JPEGs into ``(frames, annotations, problems)``.

    ``annotations`` is empty (these photos carry none). A photo that is missing, corrupt (or,
    with ``verify_images``, does not decode) or has no usable GPS position is skipped with a
    Problem; the headings of its neighbours come from the remaining good frames.
    ``keep_unplaced`` (``detect --boxes-only``): a photo without GPS is kept, with a null pose.
    """
    root = Path(root)
    photos = list_photos(root)
    problems: list[Problem] = []
    infos: list[tuple[Path, ExifInfo | None]] = []
    for p in photos:
        try:
            info = checked_image(read_exif_info, p, verify_images)
        except InputError as err:
            problems.append(corrupt_frame(p, err))
            info = None
        infos.append((p, info))

    if infos and all(info is not None and info.taken is not None for _, info in infos):
        order = sorted(infos, key=lambda pi: (pi[1].taken, natural_key(pi[0].name)))
    else:
        order = infos  # already natural-sorted by name

    rows: list[dict] = []
    unplaced: list[dict] = []
    magnetic = 0
    for frame, (p, info) in enumerate(order):
        if info is None:
            continue
        problems.extend(info.problems)
        if info.gps_problem is not None and keep_unplaced:
            problems.append(
                replace(
                    info.gps_problem,
                    skips=SKIPS_NOTHING,
                    message=info.gps_problem.message.replace(
                        "frame skipped", "kept without a position"
                    ),
                )
            )
            unplaced.append(
                {
                    "segment": name,
                    "image": p.name,
                    "frame": frame,
                    "camera_lat": None,
                    "camera_lon": None,
                    "camera_heading": None,
                    "width": info.width,
                    "height": info.height,
                    "heading_source": NO_HEADING,
                }
            )
            continue
        if info.gps_problem is not None:
            problems.append(info.gps_problem)
            continue
        source = "trajectory"
        if info.direction is not None:
            source = "exif-magnetic" if info.direction_ref == "M" else "exif"
            magnetic += info.direction_ref == "M"
        rows.append(
            {
                "segment": name,
                "image": p.name,
                "frame": frame,
                "camera_lat": info.lat,
                "camera_lon": info.lon,
                "camera_heading": info.direction,
                "width": info.width,
                "height": info.height,
                "heading_source": source,
                "_path": str(p),
            }
        )
    rows = fill_headings(rows, problems) + unplaced
    rows.sort(key=lambda r: r["frame"])
    if magnetic:
        problems.append(
            Problem(
                str(root),
                f"{magnetic} frame(s) give GPSImgDirection relative "
                "to magnetic north (GPSImgDirectionRef M); used uncorrected, the "
                "declination is unknown",
                "magnetic-heading",
                SKIPS_NOTHING,
            )
        )
    return frames_frame(rows), annotations_frame([]), problems
