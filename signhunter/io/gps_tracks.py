"""GPS tracks recorded beside a video: GPX, NMEA (RMC and GGA) and CSV, read into a
:class:`GpsTrack` that gives a position and heading at any time within its span.

- **GPX** (read with gpxpy): every point of every track segment that has a time; a GPX 1.0
  ``<course>`` is the point's heading. The document is checked with defusedxml first (no
  entity expansion).
- **NMEA 0183**: ``$..RMC`` (time, date, status, position, course over ground) and ``$..GGA``
  (time, fix quality, position) of any talker (GP, GN, GL, ...). A sentence whose checksum is
  missing or wrong is skipped and counted; so is one without a fix (RMC status V, GGA quality
  0). A GGA takes its date from the last RMC before it; with no RMC at all the times are
  seconds of the day (not absolute). RMC's course is the heading when the speed is at least 1 km/h.
- **CSV**: ``time, lat, lon[, heading]`` (names in any case); ``time`` ISO-8601 (absolute) or
  seconds: Unix seconds from 946684800 (2000-01-01) on, below that seconds on the video's own
  clock (0 = the video's first frame).

Positions are interpolated linearly in time (exact enough at 1 s spacing), headings on the
circle (359 to 1 degree passes through 0). Where the track gives no heading, it is the bearing
of travel (:func:`signhunter.io.trajectory.headings_from_track`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import timezone
from functools import cached_property
from pathlib import Path

import numpy as np

from signhunter.errors import InputError
from signhunter.geo import HAVERSINE_R, bearing_deg
from signhunter.io.trajectory import MIN_MOVE_M

EPOCH_FROM = 946684800.0  # 2000-01-01T00:00:00Z: a number at least this is Unix seconds
TRACK_SUFFIXES = (".gpx", ".nmea", ".csv")  # a video's track beside it, in this order
# what a track's times count: Unix seconds (UTC); seconds of an unknown day (NMEA without a
# date); seconds of the video (0 = its first frame)
CLOCKS = ("utc", "day", "video")


@dataclass(frozen=True)
class GpsTrack:
    """Timed GPS points, strictly increasing in time. ``heading`` is NaN where the source gives
    none. ``clock``: what the times count (:data:`CLOCKS`). ``skipped``: ``(reason, count)``
    of the points left out."""

    time_s: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    heading: np.ndarray
    path: str = ""
    clock: str = "utc"
    skipped: tuple[tuple[str, int], ...] = field(default=())

    def __post_init__(self) -> None:
        path = self.path or None
        if self.clock not in CLOCKS:
            raise InputError(f"track clock {self.clock!r}: expected one of {CLOCKS}", path)
        arrays = {}
        for name in ("time_s", "lat", "lon", "heading"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.ndim != 1:
                raise InputError(f"track {name}: expected a 1-D array, got shape {a.shape}", path)
            arrays[name] = a
            object.__setattr__(self, name, a)
        n = len(arrays["time_s"])
        lengths = {k: len(v) for k, v in arrays.items()}
        if set(lengths.values()) != {n}:
            raise InputError(f"track arrays of unequal lengths {lengths}: expected equal", path)
        if n < 2:
            raise InputError(f"expected at least 2 GPS points with a time, found {n}", path)
        t, lat, lon, h = (arrays[k] for k in ("time_s", "lat", "lon", "heading"))
        if not np.isfinite(t).all() or not (np.diff(t) > 0).all():
            raise InputError("track times: expected finite and strictly increasing", path)
        if not (np.isfinite(lat).all() and np.isfinite(lon).all()):
            raise InputError("track positions: expected finite latitudes and longitudes", path)
        if (np.abs(lat) > 90).any() or (np.abs(lon) > 180).any():
            raise InputError("track positions: expected |lat| <= 90 and |lon| <= 180", path)
        given = h[~np.isnan(h)]
        if not (np.isfinite(given) & (given >= 0) & (given < 360)).all():
            raise InputError("track headings: expected degrees in [0, 360) or NaN", path)

    def __len__(self) -> int:
        return len(self.time_s)

    @property
    def start_s(self) -> float:
        return float(self.time_s[0])

    @property
    def end_s(self) -> float:
        return float(self.time_s[-1])

    @cached_property
    def _derived(self) -> dict[int, float]:
        return {}  # point -> bearing of travel, filled as asked for

    def point_heading(self, i: int) -> float:
        """Point ``i``'s heading: the track's own, else the bearing of travel through it, as
        :func:`signhunter.io.trajectory.headings_from_track` gives it (between the nearest
        points at least 1 m away before and after); NaN where the track never moved 1 m.
        Worked out per point when asked, so a long stop costs only the points asked for."""
        own = float(self.heading[i])
        if not math.isnan(own):
            return own
        if i not in self._derived:
            j, k = self._moved(i, -1), self._moved(i, 1)
            if j is not None and k is not None and self._metres(j, k) >= MIN_MOVE_M:
                a, b = j, k  # the central difference
            elif k is not None:
                a, b = i, k  # the start of the track (or a stop just before a move)
            elif j is not None:
                a, b = j, i  # its end
            else:
                a = b = None  # never moved 1 m
            self._derived[i] = (
                math.nan
                if a is None
                else float(bearing_deg(self.lat[a], self.lon[a], self.lat[b], self.lon[b]))
            )
        return self._derived[i]

    def _metres(self, i: int, j: int) -> float:
        """Haversine between points ``i`` and ``j`` (R = 6,371,000 m, as signhunter.geo)."""
        la1, la2 = math.radians(self.lat[i]), math.radians(self.lat[j])
        dlon = math.radians(self.lon[j] - self.lon[i])
        h = math.sin((la2 - la1) / 2) ** 2 + math.cos(la1) * math.cos(la2) * math.sin(dlon / 2) ** 2
        return 2 * HAVERSINE_R * math.atan2(math.sqrt(h), math.sqrt(max(1 - h, 0.0)))

    def _moved(self, i: int, step: int) -> int | None:
        j = i + step
        while 0 <= j < len(self):
            if self._metres(i, j) >= MIN_MOVE_M:
                return j
            j += step
        return None

    def _bracket(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(times, dtype=np.float64))
        i = np.clip(np.searchsorted(self.time_s, t, side="right") - 1, 0, len(self) - 2)
        f = (t - self.time_s[i]) / (self.time_s[i + 1] - self.time_s[i])
        outside = (t < self.start_s) | (t > self.end_s) | ~np.isfinite(t)
        return t, i, f, outside

    def position_at(self, times) -> tuple[np.ndarray, np.ndarray]:
        """``(lat, lon)`` at ``times`` (seconds on the track's clock), linear in time; NaN
        outside ``[start_s, end_s]``."""
        _, i, f, outside = self._bracket(times)
        lat = self.lat[i] + f * (self.lat[i + 1] - self.lat[i])
        dlon = (self.lon[i + 1] - self.lon[i] + 180.0) % 360.0 - 180.0
        lon = (self.lon[i] + f * dlon + 180.0) % 360.0 - 180.0
        lat[outside] = np.nan
        lon[outside] = np.nan
        return lat, lon

    def heading_at(self, times) -> np.ndarray:
        """The heading at ``times``, interpolated on the circle between the points around
        each (359 and 1 degree average to 0); NaN outside the span or with no heading."""
        _, i, f, outside = self._bracket(times)
        out = np.full(len(i), np.nan)
        for n in np.flatnonzero(~outside):
            h0, h1 = self.point_heading(int(i[n])), self.point_heading(int(i[n]) + 1)
            h0 = h1 if math.isnan(h0) else h0
            h1 = h0 if math.isnan(h1) else h1
            out[n] = (h0 + f[n] * ((h1 - h0 + 180.0) % 360.0 - 180.0)) % 360.0
        return out

    def at(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(lat, lon, heading)`` at ``times``: :meth:`position_at` and :meth:`heading_at`."""
        lat, lon = self.position_at(times)
        return lat, lon, self.heading_at(times)


def track_beside(video: Path) -> Path | None:
    """The track of the same stem beside a video (``drive.gpx``, ``drive.nmea``, ``drive.csv``,
    any case), or None."""
    by_suffix = {}
    try:
        for p in video.parent.iterdir():
            if p.stem == video.stem and p.is_file() and p.suffix.lower() in TRACK_SUFFIXES:
                by_suffix.setdefault(p.suffix.lower(), p)
    except OSError:
        return None
    return next((by_suffix[s] for s in TRACK_SUFFIXES if s in by_suffix), None)


def read_track(path: str | Path) -> GpsTrack:
    """Read a GPX, NMEA or CSV track (by suffix; an unknown suffix by its first character).
    Raises InputError naming the file for one that cannot be read or has fewer than two
    timed points."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig", errors="replace")
    except FileNotFoundError:
        raise InputError("no such GPS track", path) from None
    except OSError as err:
        raise InputError(f"cannot read the GPS track ({err.strerror or err})", path) from None
    suffix = path.suffix.lower()
    head = text.lstrip()[:1]
    if suffix == ".gpx" or (suffix not in (".nmea", ".csv") and head == "<"):
        return read_gpx(text, path)
    if suffix == ".nmea" or (suffix != ".csv" and head == "$"):
        from signhunter.io.nmea import read_nmea

        return read_nmea(text, path)
    return read_csv_track(text, path)


def finish_track(points: list[tuple], path: Path, clock: str, skipped: dict) -> GpsTrack:
    """A track from ``(time, lat, lon, heading)`` points: sorted, one point per time (the
    first; a later one's heading fills a missing one), bad positions left out and counted."""
    by_time: dict[float, list] = {}
    for t, lat, lon, h in points:
        if not (math.isfinite(lat) and math.isfinite(lon)) or abs(lat) > 90 or abs(lon) > 180:
            skipped["bad position"] = skipped.get("bad position", 0) + 1
            continue
        h = float(h) % 360.0 if h is not None and math.isfinite(h) else math.nan
        if t in by_time:
            if math.isnan(by_time[t][3]):
                by_time[t][3] = h
            continue
        by_time[t] = [t, lat, lon, h]
    if not by_time:
        raise InputError("no GPS points with a time and a position", path)
    rows = np.array(sorted(by_time.values()), dtype=np.float64)
    return GpsTrack(
        rows[:, 0],
        rows[:, 1],
        rows[:, 2],
        rows[:, 3],
        path=str(path),
        clock=clock,
        skipped=tuple(sorted((k, v) for k, v in skipped.items() if v)),
    )


def read_gpx(text: str, path: Path) -> GpsTrack:
    import defusedxml.ElementTree as safe_et
    import gpxpy
    import gpxpy.gpx

    try:
        safe_et.fromstring(text.encode())
    except Exception as err:  # defusedxml's refusals and expat's syntax errors alike
        raise InputError(f"not a readable GPX file ({err})", path) from None
    try:
        gpx = gpxpy.parse(text)
    except (gpxpy.gpx.GPXException, ValueError) as err:
        raise InputError(f"not a readable GPX file ({err})", path) from None
    points, skipped = [], {"no time": 0}
    for track in gpx.tracks:
        for segment in track.segments:
            for p in segment.points:
                if p.time is None:
                    skipped["no time"] += 1
                    continue
                when = p.time if p.time.tzinfo else p.time.replace(tzinfo=timezone.utc)
                course = None if p.course is None else float(p.course)
                points.append((when.timestamp(), float(p.latitude), float(p.longitude), course))
    if not points:
        raise InputError(
            "GPX file holds no track points with a time"
            + (f" ({skipped['no time']} without one)" if skipped["no time"] else ""),
            path,
        )
    return finish_track(points, path, "utc", skipped)


def read_csv_track(text: str, path: Path) -> GpsTrack:
    import csv
    import io

    from signhunter.io.frames_table import parse_time

    reader = csv.reader(io.StringIO(text))
    header = [c.strip().lower() for c in next(reader, [])]
    missing = [c for c in ("time", "lat", "lon") if c not in header]
    if missing:
        raise InputError(
            f"CSV track without column(s) {', '.join(missing)}: expected time, lat, lon"
            f"[, heading], found {', '.join(header) or 'none'}",
            path,
        )
    col = {name: header.index(name) for name in ("time", "lat", "lon", "heading") if name in header}
    points, skipped, texts = [], {"bad row": 0}, []
    for row in reader:
        if not any(v.strip() for v in row):
            continue
        try:
            raw_t = row[col["time"]].strip()
            t = parse_time(raw_t)
            lat, lon = float(row[col["lat"]]), float(row[col["lon"]])
            h = row[col["heading"]].strip() if "heading" in col else ""
            heading = float(h) if h else None
        except (IndexError, ValueError, OverflowError):
            skipped["bad row"] += 1
            continue
        texts.append(raw_t)
        points.append((t, lat, lon, heading))
    if not points:
        raise InputError("CSV track holds no readable row of time, lat, lon", path)
    numeric = all(_is_number(s) for s in texts)
    absolute = not numeric or min(p[0] for p in points) >= EPOCH_FROM
    return finish_track(points, path, "utc" if absolute else "video", skipped)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
