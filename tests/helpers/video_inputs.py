"""Small videos and GPS tracks for the video tests, written by the tests themselves.

A frame's index is drawn as 8 vertical black/white stripes (bit b of the index in stripe b),
so which frame was sampled reads back from its JPEG whatever the codec's losses. Tracks go
north from (LAT0, LON0) at a given speed: ``north_lat(m)`` is m metres north by Haversine
(R = 6,371,000 m), so expected positions are arithmetic.
"""

from __future__ import annotations

import math
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

R = 6371000.0
LAT0, LON0 = 44.0, -73.0
T0 = datetime(2024, 5, 1, 10, 0, 0, tzinfo=timezone.utc).timestamp()
T0_ISO = "2024-05-01T10:00:00.000000Z"
W, H = 64, 48


def north_lat(metres: float) -> float:
    return LAT0 + math.degrees(metres / R)


def counter_image(k: int, width: int = W, height: int = H) -> np.ndarray:
    img = np.zeros((height, width, 3), np.uint8)
    step = width // 8
    for b in range(8):
        if (k >> b) & 1:
            img[:, b * step : (b + 1) * step] = 255
    return img


def read_counter(path) -> int:
    from signhunter.io.images import read_image

    img = read_image(path)
    step = img.shape[1] // 8
    return sum(1 << b for b in range(8) if img[:, b * step + step // 2].mean() > 128)


def write_mp4(
    path,
    n_frames: int = 40,
    fps: int = 10,
    creation: str | None = T0_ISO,
    faststart: bool = True,
    images=None,
) -> Path:
    """An MPEG-4 video of ``n_frames`` counter frames (or the RGB arrays ``images``)."""
    import av

    path = Path(path)
    frames = images if images is not None else [counter_image(k) for k in range(n_frames)]
    height, width = frames[0].shape[:2]
    with av.open(str(path), "w", options={"movflags": "faststart"} if faststart else {}) as c:
        if creation is not None:
            c.metadata["creation_time"] = creation
        s = c.add_stream("mpeg4", rate=fps)
        s.width, s.height, s.pix_fmt = width, height, "yuv420p"
        s.options = {"qscale": "2"}
        for img in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(img), "rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    return path


def iso(t: float) -> str:
    return datetime.fromtimestamp(t, timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def gpx_text(points, version: str = "1.1") -> str:
    """GPX of ``(unix time, lat, lon[, course])`` points (course written in GPX 1.0)."""
    ns = "http://www.topografix.com/GPX/" + version.replace(".", "/")
    body = []
    for p in points:
        t, lat, lon = p[:3]
        course = f"<course>{p[3]!r}</course>" if len(p) > 3 and p[3] is not None else ""
        body.append(f'<trkpt lat="{lat!r}" lon="{lon!r}"><time>{iso(t)}</time>{course}</trkpt>')
    return (
        f'<?xml version="1.0"?><gpx version="{version}" creator="test" xmlns="{ns}">'
        f"<trk><trkseg>{''.join(body)}</trkseg></trk></gpx>"
    )


def north_track(n: int = 6, speed: float = 10.0, t0: float = T0, spacing_s: float = 1.0):
    """Points going north at ``speed`` m/s, one every ``spacing_s`` from ``t0``."""
    return [(t0 + i * spacing_s, north_lat(speed * i * spacing_s), LON0) for i in range(n)]


def write_gpx(path, points, version: str = "1.1") -> Path:
    Path(path).write_text(gpx_text(points, version))
    return Path(path)


def _nmea(body: str) -> str:
    x = 0
    for ch in body:
        x ^= ord(ch)
    return f"${body}*{x:02X}"


def _ddmm(value: float, pos: str, neg: str, width: int) -> tuple[str, str]:
    a = abs(value)
    deg = int(a)
    return f"{deg:0{width}d}{(a - deg) * 60:09.6f}", pos if value >= 0 else neg


def rmc(t: float, lat: float, lon: float, knots: float = 19.4, course: float = 0.0, ok=True):
    when = datetime.fromtimestamp(t, timezone.utc)
    la, ns = _ddmm(lat, "N", "S", 2)
    lo, ew = _ddmm(lon, "E", "W", 3)
    status = "A" if ok else "V"
    return _nmea(
        f"GPRMC,{when:%H%M%S}.{when.microsecond // 10000:02d},{status},{la},{ns},{lo},{ew},"
        f"{knots:.1f},{course:.1f},{when:%d%m%y},,,A"
    )


def gga(t: float, lat: float, lon: float, quality: int = 1):
    when = datetime.fromtimestamp(t, timezone.utc)
    la, ns = _ddmm(lat, "N", "S", 2)
    lo, ew = _ddmm(lon, "E", "W", 3)
    return _nmea(
        f"GNGGA,{when:%H%M%S}.{when.microsecond // 10000:02d},{la},{ns},{lo},{ew},{quality},"
        "08,0.9,100.0,M,-30.0,M,,"
    )
