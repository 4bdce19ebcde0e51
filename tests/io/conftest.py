"""Builders for reader tests: tiny JPEGs (with EXIF GPS when asked) and ARTS segments on disk."""

from __future__ import annotations

import io
from fractions import Fraction
from pathlib import Path

import pytest
from PIL import Image
from PIL.TiffImagePlugin import IFDRational

from signhunter.io.arts_xml import annotation_xml

W, H = 64, 48


def jpeg_bytes(width: int = W, height: int = H, colour=(200, 30, 30), exif=None) -> bytes:
    buf = io.BytesIO()
    im = Image.new("RGB", (width, height), colour)
    if exif is None:
        im.save(buf, "JPEG", quality=90)
    else:
        im.save(buf, "JPEG", quality=90, exif=exif)
    return buf.getvalue()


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


def sign(
    sign_id="R1-1_44.1_-73.2",
    label="R1-1",
    box=(10, 5, 30, 25),
    lat=44.1001,
    lon=-73.2001,
    side="right",
    assembly=False,
) -> dict:
    x1, y1, x2, y2 = box
    return dict(
        sign_id=sign_id,
        label=label,
        x1=x1,
        y1=y1,
        x2=x2,
        y2=y2,
        lat=lat,
        lon=lon,
        side=side,
        assembly=assembly,
    )


def write_arts_frame(
    seg: Path,
    stem: str,
    lat=44.1,
    lon=-73.2,
    heading=90.0,
    objects=(),
    xml: bytes | str | None = None,
    image: bytes | None | bool = True,
) -> None:
    """One frame of an ARTS segment: Annotations/stem.xml and JPEGImages/stem.jpg.

    ``xml``: raw document text instead of the writer's; ``image``: bytes to write, True for a
    valid JPEG, False/None for no image.
    """
    (seg / "Annotations").mkdir(parents=True, exist_ok=True)
    (seg / "JPEGImages").mkdir(parents=True, exist_ok=True)
    if xml is None:
        xml = annotation_xml(f"{stem}.jpg", W, H, lat, lon, heading, list(objects))
    if xml is not False:
        (seg / "Annotations" / f"{stem}.xml").write_bytes(
            xml.encode() if isinstance(xml, str) else xml
        )
    if image is True:
        image = jpeg_bytes()
    if image:
        (seg / "JPEGImages" / f"{stem}.jpg").write_bytes(image)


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


LUND = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "opensfm-lund"


@pytest.fixture
def lund() -> Path:
    for candidate in (LUND, Path("/work/shared/data/opensfm-lund")):
        if candidate.is_dir():
            return candidate
    pytest.skip("the opensfm-lund images are not here")
