"""ARTS v2 segments on disk for tests: tiny JPEGs, annotated signs, one frame at a time; and
where the opensfm-lund images lie."""

from __future__ import annotations

import io
from pathlib import Path

from PIL import Image

from signhunter.io.arts_xml import annotation_xml

W, H = 64, 48


def lund_dir() -> Path:
    """The opensfm-lund images: shared/ beside the repository (in CI too), else /work/shared
    where this checkout moved; the first of them when neither holds the images."""
    candidates = (
        Path(__file__).resolve().parents[2].parent / "shared" / "data" / "opensfm-lund",
        Path("/work/shared/data/opensfm-lund"),
    )
    return next((p for p in candidates if p.is_dir()), candidates[0])


def jpeg_bytes(width: int = W, height: int = H, colour=(200, 30, 30), exif=None) -> bytes:
    buf = io.BytesIO()
    im = Image.new("RGB", (width, height), colour)
    if exif is None:
        im.save(buf, "JPEG", quality=90)
    else:
        im.save(buf, "JPEG", quality=90, exif=exif)
    return buf.getvalue()


def sign(
    sign_id="R1-1_44.1_-73.2",
    label="R1-1",
    box=(10, 5, 30, 25),
    lat=44.1001,
    lon=-73.2001,
    side="right",
    assembly=False,
) -> dict:
    """One annotated sign of a frame, as :func:`annotation_xml` takes it."""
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
