"""NMEA 0183 tracks: ``$..RMC`` and ``$..GGA`` sentences of any talker, read into a
:class:`~signhunter.io.gps_tracks.GpsTrack` (:func:`~signhunter.io.gps_tracks.read_track` picks
this reader for a ``.nmea`` file or a text that starts with ``$``).

A sentence whose checksum is missing or wrong is skipped and counted; so is one without a fix
(RMC status V, GGA quality 0) and one that cannot be read. A GGA takes its date from the last
RMC before it (GGAs before the first RMC take that one's); with no RMC at all the times are
seconds of the day (not absolute). RMC's course over
ground is the heading when the speed is at least :data:`MIN_SPEED_KMH`.
"""

from __future__ import annotations

from datetime import date, datetime, timezone
from pathlib import Path

from signhunter.errors import InputError
from signhunter.io.gps_tracks import GpsTrack, finish_track

MIN_SPEED_KMH = 1.0  # below this an NMEA course over ground is noise
KNOT_KMH = 1.852


def _checksum_ok(sentence: str) -> bool:
    body, star, given = sentence[1:].partition("*")
    if not star or len(given.strip()) < 2:
        return False
    value = 0
    for ch in body:
        value ^= ord(ch)
    try:
        return value == int(given.strip()[:2], 16)
    except ValueError:
        return False


def _nmea_degrees(value: str, hemisphere: str) -> float:
    """``ddmm.mmmm`` (or ``dddmm.mmmm``) and N/S/E/W to signed degrees."""
    raw = float(value)
    deg = int(raw // 100)
    out = deg + (raw - 100 * deg) / 60.0
    if hemisphere.upper() in ("S", "W"):
        return -out
    if hemisphere.upper() not in ("N", "E"):
        raise ValueError(f"hemisphere {hemisphere!r}")
    return out


def _seconds_of_day(value: str) -> float:
    hh, mm, ss = int(value[0:2]), int(value[2:4]), float(value[4:])
    if not (0 <= hh < 24 and 0 <= mm < 60 and 0 <= ss < 61):
        raise ValueError(f"time {value!r}")
    return hh * 3600 + mm * 60 + ss


def read_nmea(text: str, path: Path) -> GpsTrack:
    skipped = {"bad checksum": 0, "no fix": 0, "unreadable sentence": 0}
    entries = []  # [seconds of day, date or None, lat, lon, heading or None]
    for line in text.splitlines():
        start = line.find("$")
        if start < 0:
            continue
        sentence = line[start:].strip()
        fields = sentence[1:].partition("*")[0].split(",")
        kind = fields[0][-3:].upper()
        if kind not in ("RMC", "GGA"):
            continue
        if not _checksum_ok(sentence):
            skipped["bad checksum"] += 1
            continue
        try:
            if kind == "RMC":
                if fields[2].upper() != "A":
                    skipped["no fix"] += 1
                    continue
                tod = _seconds_of_day(fields[1])
                d = fields[9]
                yy = int(d[4:6])
                day = date(2000 + yy if yy < 80 else 1900 + yy, int(d[2:4]), int(d[0:2]))
                lat, lon = _nmea_degrees(fields[3], fields[4]), _nmea_degrees(fields[5], fields[6])
                speed = float(fields[7]) * KNOT_KMH if fields[7] else None
                course = float(fields[8]) if fields[8] else None
                if speed is not None and speed < MIN_SPEED_KMH:
                    course = None
                entries.append([tod, day, lat, lon, course])
            else:
                if not fields[6] or int(fields[6]) == 0:
                    skipped["no fix"] += 1
                    continue
                tod = _seconds_of_day(fields[1])
                lat, lon = _nmea_degrees(fields[2], fields[3]), _nmea_degrees(fields[4], fields[5])
                entries.append([tod, None, lat, lon, None])
        except (IndexError, ValueError):
            skipped["unreadable sentence"] += 1
    if not entries:
        raise InputError(
            "no NMEA RMC or GGA sentence with a fix"
            + "".join(f"; {n} {why}" for why, n in skipped.items() if n),
            path,
        )
    days = [e[1] for e in entries]
    absolute = any(d is not None for d in days)
    last = next((d for d in days if d is not None), None)
    points, offset, previous = [], 0.0, None
    for tod, day, lat, lon, course in entries:
        if absolute:
            last = day or last
            # a GGA just after midnight, before the next RMC, is on the next day
            if day is None and previous is not None and tod < previous - 43200:
                offset = 86400.0
            elif day is not None:
                offset = 0.0
            midnight = datetime(last.year, last.month, last.day, tzinfo=timezone.utc)
            t = midnight.timestamp() + tod + offset
        else:
            if previous is not None and tod < previous - 43200:
                offset += 86400.0
            t = tod + offset
        previous = tod
        points.append((t, lat, lon, course))
    return finish_track(points, path, "utc" if absolute else "day", skipped)
