"""Builders for reader tests: tiny JPEGs (with EXIF GPS when asked) and ARTS segments on disk."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest
from arts_builders import H, W, jpeg_bytes, lund_dir, sign, write_arts_frame
from PIL import Image
from PIL.TiffImagePlugin import IFDRational


def _dms(value: float) -> tuple:
    """Degrees to EXIF (deg, min, sec) rationals, exact to 1e-6 arc-second."""
    value = abs(value)
    deg = int(value)
    minutes_f = (value - deg) * 60
    minutes = int(minutes_f)
    sec = Fraction((minutes_f - minutes) * 60).limit_denominator(10**6)
    return (IFDRational(deg), IFDRational(minutes), IFDRational(sec.numerator, sec.denominator))


def gps_exif(lat=None, lon=None, direction=None, ref="T", taken=None, raw_gps=None) -> Image.Exif:
    """An Exif block with a GPS IFD (Pillow writes it) and optional DateTimeOriginal."""
    exif = Image.Exif()
    gps = exif.get_ifd(0x8825)
    if lat is not None:
        gps[1] = "N" if lat >= 0 else "S"
        gps[2] = _dms(lat)
    if lon is not None:
        gps[3] = "E" if lon >= 0 else "W"
        gps[4] = _dms(lon)
    if direction is not None:
        gps[16] = ref
        gps[17] = IFDRational(
            Fraction(direction).limit_denominator(10**4).numerator,
            Fraction(direction).limit_denominator(10**4).denominator,
        )
    if raw_gps:
        gps.update(raw_gps)
    if taken is not None:
        exif.get_ifd(0x8769)[36867] = taken
    return exif


def write_photo(folder: Path, name: str, **exif_kw) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / name
    p.write_bytes(jpeg_bytes(exif=gps_exif(**exif_kw) if exif_kw else None))
    return p


def write_arts_track(seg: Path, n: int, lat0=44.1, lon0=-73.2, step_deg=0.0001, objects=None):
    """``n`` frames heading north in a straight line, stems 000000.."""
    for i in range(n):
        write_arts_frame(
            seg,
            f"{i:06d}",
            lat=lat0 + i * step_deg,
            lon=lon0,
            heading=0.0,
            objects=(objects or {}).get(i, ()),
        )


class Builders:
    jpeg_bytes = staticmethod(jpeg_bytes)
    gps_exif = staticmethod(gps_exif)
    write_photo = staticmethod(write_photo)
    write_arts_frame = staticmethod(write_arts_frame)
    write_arts_track = staticmethod(write_arts_track)
    sign = staticmethod(sign)
    W, H = W, H


@pytest.fixture
def mk() -> type[Builders]:
    return Builders


@pytest.fixture
def lund() -> Path:
    path = lund_dir()
    if not path.is_dir():
        pytest.skip("the opensfm-lund images are not here")
    return path
