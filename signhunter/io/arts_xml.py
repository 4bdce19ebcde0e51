"""One ARTS v2 annotation XML, both ways: :func:`parse_annotation_xml` and :func:`annotation_xml`.

The camera pose is ``annotation/Location`` with ``Latitude``, ``Longitude`` and ``Cam_DOM``
(heading); each ``annotation/object`` is one sign in that image with ``id``, ``name`` (class),
``bndbox`` (VOC), ``location/latitude`` and ``location/longitude`` (the sign), and
``attributes/side`` and ``attributes/assembly``. The quirks handled are listed in
:mod:`signhunter.io.arts`; XML is parsed with defusedxml (no entity expansion, no external
references).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from signhunter.io.problems import SKIPS_FRAME, SKIPS_NOTHING, SKIPS_OBJECT, Problem
from signhunter.io.trajectory import normalise_heading

_TRUE = {"true", "1", "yes"}
_FALSE = {"false", "0", "no"}
HEADING_RANGE = (-360.0, 360.0)  # accepted before normalising to [0, 360): both conventions
# <location>none</location>: a sign whose position is not known (a real photograph's own sign
# in a `synth --backgrounds` frame): read as a box with null lat/lon, never a problem
BOX_ONLY_LOCATION = "none"


# --------------------------------------------------------------------------- parsed records


@dataclass(frozen=True)
class ArtsObject:
    """One sign of one image, converted to the table conventions (0-based float box edges)."""

    sign_id: str
    label: str
    x1: float
    y1: float
    x2: float
    y2: float
    lat: float | None  # None: a box-only object (BOX_ONLY_LOCATION)
    lon: float | None
    side: str
    side_raw: str
    assembly: bool


@dataclass
class ArtsAnnotation:
    """One parsed XML: the camera pose, the image size it states, its good objects, problems.

    ``camera_heading`` is None when ``<Cam_DOM>`` is absent (the segment reader then derives
    it from the trajectory); ``width``/``height`` are None when ``<size>`` gives none.
    """

    filename: str
    width: int | None
    height: int | None
    camera_lat: float
    camera_lon: float
    camera_heading: float | None
    objects: list[ArtsObject] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)


class FrameRejected(Exception):
    """A frame-level problem: the whole frame is skipped."""

    def __init__(self, problem: Problem):
        super().__init__(str(problem))
        self.problem = problem


# --------------------------------------------------------------------------- small parsers


def _text(elem: ET.Element | None, path: str) -> str | None:
    """Stripped text of the child at ``path`` (case-sensitive, relative), None when absent/empty."""
    if elem is None:
        return None
    child = elem.find(path)
    if child is None or child.text is None:
        return None
    text = child.text.strip()
    return text or None


def _number(text: str | None) -> float | None:
    """A float from text, None when missing or not a number (NaN/inf come back as floats)."""
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def _check_position(lat: float | None, lon: float | None, lat_txt, lon_txt) -> str | None:
    """Why a latitude/longitude pair is unusable, or None when it is fine."""
    if lat_txt is None or lon_txt is None:
        missing = [n for n, t in (("latitude", lat_txt), ("longitude", lon_txt)) if t is None]
        return "missing " + " and ".join(missing)
    if lat is None or lon is None:
        return f"non-numeric position ({lat_txt!r}, {lon_txt!r})"
    if not (math.isfinite(lat) and math.isfinite(lon)):
        return f"NaN or infinite position ({lat_txt}, {lon_txt})"
    if abs(lat) > 90.0:
        return f"latitude {lat_txt} out of range [-90, 90]"
    if abs(lon) > 180.0:
        return f"longitude {lon_txt} out of range [-180, 180]"
    return None


def parse_side(text: str | None) -> str:
    t = (text or "").strip().lower()
    return t if t in ("left", "right") else "unknown"


def parse_bool(text: str | None) -> bool | None:
    """True/False/1/0/yes/no in any case; None for anything else."""
    t = (text or "").strip().lower()
    if t in _TRUE:
        return True
    if t in _FALSE:
        return False
    return None


def _positive_int(text: str | None) -> int | None:
    v = _number(text)
    if v is None or not math.isfinite(v) or v <= 0 or v != int(v):
        return None
    return int(v)


# --------------------------------------------------------------------------- one XML


def parse_annotation_xml(
    data: bytes, path: str | Path, image_wh: tuple[int, int] | None = None
) -> ArtsAnnotation:
    """Parse one ARTS v2 XML document.

    ``image_wh``: the image's real size (from its header) to check boxes against; when None the
    XML's ``<size>`` is used, and without either, boxes are only checked for being non-empty.
    Raises :class:`FrameRejected` for a document that does not parse, has no usable
    ``<Location>``, or a NaN/out-of-range camera position or heading. Object-level problems are
    collected in ``.problems`` and the object is left out (or kept, where the problem says so).
    """
    path = str(path)
    from defusedxml import DefusedXmlException
    from defusedxml.ElementTree import ParseError, fromstring

    try:
        root = fromstring(data)
    except ParseError as err:
        raise FrameRejected(
            Problem(path, f"XML does not parse ({err})", "bad-xml", SKIPS_FRAME)
        ) from None
    except DefusedXmlException as err:
        raise FrameRejected(
            Problem(path, f"XML refused ({type(err).__name__})", "bad-xml", SKIPS_FRAME)
        ) from None
    if root.tag != "annotation":
        raise FrameRejected(
            Problem(
                path, f"root element is <{root.tag}>, expected <annotation>", "bad-xml", SKIPS_FRAME
            )
        )

    loc = root.find("Location")
    if loc is None:
        raise FrameRejected(
            Problem(path, "no <Location> (camera position)", "missing-location", SKIPS_FRAME)
        )
    lat_txt, lon_txt = _text(loc, "Latitude"), _text(loc, "Longitude")
    if lat_txt is None and lon_txt is None:
        raise FrameRejected(
            Problem(
                path, "<Location> has no <Latitude>/<Longitude>", "missing-location", SKIPS_FRAME
            )
        )
    lat, lon = _number(lat_txt), _number(lon_txt)
    why = _check_position(lat, lon, lat_txt, lon_txt)
    if why:
        raise FrameRejected(Problem(path, f"camera {why}", "bad-coordinate", SKIPS_FRAME))
    if lat == 0.0 and lon == 0.0:
        raise FrameRejected(
            Problem(path, "camera position is 0, 0 (no GPS fix)", "bad-coordinate", SKIPS_FRAME)
        )
    heading_txt = _text(loc, "Cam_DOM")
    heading = None
    if heading_txt is not None:
        h = _number(heading_txt)
        if h is None or not math.isfinite(h) or not HEADING_RANGE[0] <= h <= HEADING_RANGE[1]:
            raise FrameRejected(
                Problem(
                    path,
                    f"camera heading <Cam_DOM> {heading_txt!r} is not a number in [-360, 360]",
                    "bad-coordinate",
                    SKIPS_FRAME,
                )
            )
        heading = normalise_heading(h)

    size = root.find("size")
    width = _positive_int(_text(size, "width"))
    height = _positive_int(_text(size, "height"))
    ann = ArtsAnnotation(
        filename=_text(root, "filename") or "",
        width=width,
        height=height,
        camera_lat=float(lat),
        camera_lon=float(lon),
        camera_heading=heading,
    )
    bounds = image_wh or ((width, height) if width and height else None)
    seen: set[str] = set()
    for index, obj in enumerate(root.findall("object")):
        parsed = _parse_object(obj, index, path, bounds, ann.problems)
        if parsed is None:
            continue
        if parsed.sign_id in seen:
            ann.problems.append(
                Problem(
                    path,
                    f"object {index}: sign id {parsed.sign_id!r} appears twice in this "
                    "image; the repeat is left out",
                    "duplicate-id",
                    SKIPS_OBJECT,
                )
            )
            continue
        seen.add(parsed.sign_id)
        ann.objects.append(parsed)
    return ann


def _parse_object(
    obj: ET.Element, index: int, path: str, bounds, problems: list[Problem]
) -> ArtsObject | None:
    raw_id = _text(obj, "id")
    label = _text(obj, "name")
    what = f"object {index}" + (f" ({raw_id})" if raw_id else "")

    def bad(kind: str, message: str, skips: str = SKIPS_OBJECT) -> None:
        problems.append(Problem(path, f"{what}: {message}", kind, skips))

    if label is None:
        bad("missing-label", "no <name> (class); left out")
        return None

    sloc = obj.find("location")
    slat_txt, slon_txt = _text(sloc, "latitude"), _text(sloc, "longitude")
    slat, slon = _number(slat_txt), _number(slon_txt)
    box_only = sloc is not None and (sloc.text or "").strip() == BOX_ONLY_LOCATION and not len(sloc)
    why = None if box_only else _check_position(slat, slon, slat_txt, slon_txt)
    if why:
        bad("bad-sign-position", f"sign {why}; left out")
        return None

    box = obj.find("bndbox")
    texts = [_text(box, t) for t in ("xmin", "ymin", "xmax", "ymax")]
    values = [_number(t) for t in texts]
    if box is None or any(v is None or not math.isfinite(v) for v in values):
        bad("bad-box", f"box {texts} is missing or not numeric; left out")
        return None
    xmin, ymin, xmax, ymax = values
    # VOC: 1-based inclusive indices -> 0-based edges (the inclusive last index is the edge)
    x1, y1, x2, y2 = xmin - 1.0, ymin - 1.0, xmax, ymax
    if x2 <= x1 or y2 <= y1:
        bad(
            "bad-box",
            f"empty box (xmin {texts[0]} xmax {texts[2]}, ymin {texts[1]} "
            f"ymax {texts[3]}); left out",
        )
        return None
    if bounds is not None:
        w, h = bounds
        if x1 >= w or y1 >= h or x2 <= 0 or y2 <= 0:
            bad("bad-box", f"box {texts} lies outside the {w}x{h} image; left out")
            return None
        if x1 < 0 or y1 < 0 or x2 > w or y2 > h:
            x1, y1, x2, y2 = max(x1, 0.0), max(y1, 0.0), min(x2, float(w)), min(y2, float(h))
            bad(
                "box-clipped",
                f"box {texts} reaches outside the {w}x{h} image; clipped to it",
                SKIPS_NOTHING,
            )

    side_raw = _text(obj, "attributes/side") or _text(obj, "side") or ""
    assembly_txt = _text(obj, "attributes/assembly") or _text(obj, "assembly")
    assembly = parse_bool(assembly_txt) if assembly_txt is not None else False
    if assembly is None:
        bad(
            "bad-assembly",
            f"<assembly> {assembly_txt!r} is not True/False; read as False",
            SKIPS_NOTHING,
        )
        assembly = False

    sign_id = raw_id
    if sign_id is None:
        # ARTS ids are "<class>_<lat>_<lon>" of the sign; the same text in every frame that
        # sees the sign, so the derived id still links the sign across frames.
        sign_id = f"{label}_{slat_txt}_{slon_txt}"
        bad("missing-id", f"no <id>; using {sign_id!r} (class and sign position)", SKIPS_NOTHING)

    return ArtsObject(
        sign_id=sign_id,
        label=label,
        x1=float(x1),
        y1=float(y1),
        x2=float(x2),
        y2=float(y2),
        lat=None if box_only else float(slat),
        lon=None if box_only else float(slon),
        side=parse_side(side_raw),
        side_raw=side_raw,
        assembly=bool(assembly),
    )


# --------------------------------------------------------------------------- writer


def _fmt(value: float) -> str:
    """Shortest text that reads back as the same float64 (never rounds a position)."""
    return repr(float(value))


def _side_text(side: str) -> str:
    s = str(side)
    return {"left": "Left", "right": "Right"}.get(s.lower(), s)


def annotation_xml(
    filename: str,
    width: int,
    height: int,
    camera_lat: float,
    camera_lon: float,
    camera_heading: float,
    objects: Iterable[Mapping],
) -> bytes:
    """One ARTS v2 annotation XML (UTF-8 bytes), as :func:`parse_annotation_xml` reads it.

    ``objects``: mappings with ``sign_id``, ``label``, ``x1, y1, x2, y2`` (0-based float pixel
    edges), ``lat``, ``lon`` (the sign), and optional ``side`` (left/right/other text; default
    "unknown") and ``assembly`` (bool; default False). Boxes become VOC 1-based inclusive
    indices: ``xmin = round(x1) + 1``, ``xmax = round(x2)`` (at least ``xmin``: one pixel), so
    integer boxes read back exactly and others to the nearest pixel edge. Positions and the
    heading are written with ``repr`` and read back as the same float.
    """
    root = ET.Element("annotation")
    ET.SubElement(root, "folder")
    ET.SubElement(root, "filename").text = str(filename)
    size = ET.SubElement(root, "size")
    ET.SubElement(size, "width").text = str(int(width))
    ET.SubElement(size, "height").text = str(int(height))
    ET.SubElement(size, "depth").text = "3"
    loc = ET.SubElement(root, "Location")
    ET.SubElement(loc, "Latitude").text = _fmt(camera_lat)
    ET.SubElement(loc, "Longitude").text = _fmt(camera_lon)
    ET.SubElement(loc, "Altitude").text = "0"
    ET.SubElement(loc, "Cam_DOM").text = _fmt(camera_heading)
    for o in objects:
        obj = ET.SubElement(root, "object")
        ET.SubElement(obj, "id").text = str(o["sign_id"])
        ET.SubElement(obj, "name").text = str(o["label"])
        ET.SubElement(obj, "truncated").text = "0"
        ET.SubElement(obj, "difficult").text = "0"
        sloc = ET.SubElement(obj, "location")
        if o.get("lat") is None or o.get("lon") is None:
            sloc.text = BOX_ONLY_LOCATION  # a sign whose position is not known: a box only
        else:
            ET.SubElement(sloc, "latitude").text = _fmt(o["lat"])
            ET.SubElement(sloc, "longitude").text = _fmt(o["lon"])
        xmin, ymin = round(float(o["x1"])) + 1, round(float(o["y1"])) + 1
        xmax, ymax = max(round(float(o["x2"])), xmin), max(round(float(o["y2"])), ymin)
        box = ET.SubElement(obj, "bndbox")
        for tag, v in (("xmin", xmin), ("ymin", ymin), ("xmax", xmax), ("ymax", ymax)):
            ET.SubElement(box, tag).text = str(int(v))
        attrs = ET.SubElement(obj, "attributes")
        ET.SubElement(attrs, "assembly").text = (
            "True" if bool(o.get("assembly", False)) else "False"
        )
        ET.SubElement(attrs, "side").text = _side_text(o.get("side", "unknown"))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"
