"""Fuzzing the readers and the geodesy (Hypothesis): no exception but the documented one.

The ARTS XML parser and the EXIF reader take any bytes a folder may hold; the table reader any
file; the geodesy any pose and offset a survey may produce. Each either answers or raises its
one-line error (FrameRejected, InputError, SchemaError), never a traceback of another kind.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from signhunter.errors import SignhunterError
from signhunter.geo import haversine_m, offset_to_position, position_to_offset
from signhunter.io.arts_xml import FrameRejected, parse_annotation_xml

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

_TAGS = st.sampled_from(
    ["annotation", "Location", "Latitude", "Longitude", "Cam_DOM", "object", "id", "name",
     "bndbox", "xmin", "ymin", "xmax", "ymax", "location", "latitude", "longitude", "size",
     "width", "height", "attributes", "side", "assembly", "filename"]
)  # fmt: skip
_TEXT = st.one_of(
    st.text(max_size=12),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**12), 10**12).map(str),
)


@st.composite
def _xml_trees(draw, depth=3):
    tag = draw(_TAGS)
    if depth == 0 or draw(st.booleans()):
        text = draw(_TEXT).replace("<", "").replace("&", "")
        return f"<{tag}>{text}</{tag}>"
    kids = draw(st.lists(_xml_trees(depth=depth - 1), max_size=5))
    return f"<{tag}>{''.join(kids)}</{tag}>"


@FAST
@given(st.binary(max_size=400))
def test_any_bytes_parse_or_are_rejected(data):
    try:
        parse_annotation_xml(data, "x.xml", (640, 480))
    except FrameRejected:
        pass


@FAST
@given(_xml_trees())
def test_any_arts_like_document_parses_or_is_rejected(tree):
    doc = f"<annotation>{tree}</annotation>".encode()
    try:
        ann = parse_annotation_xml(doc, "x.xml", (640, 480))
    except FrameRejected:
        return
    for o in ann.objects:  # what is accepted is usable: boxes inside the image, finite
        assert 0 <= o.x1 < o.x2 <= 640 and 0 <= o.y1 < o.y2 <= 480


@FAST
@given(st.binary(max_size=600))
def test_any_file_as_an_image_header_is_read_or_refused(tmp_path_factory, data):
    from signhunter.io.exif import read_exif_info
    from signhunter.io.images import image_size, read_image

    path = tmp_path_factory.mktemp("fuzz") / "x.jpg"
    path.write_bytes(b"\xff\xd8" + data)
    for read in (image_size, read_exif_info, read_image):
        try:
            read(path)
        except SignhunterError:
            pass


@FAST
@given(st.binary(max_size=600))
def test_any_file_as_a_table_is_read_or_refused(tmp_path_factory, data):
    from signhunter.tables import read_table

    path = tmp_path_factory.mktemp("fuzz") / "t.parquet"
    path.write_bytes(b"PAR1" + data)
    try:
        read_table(path, "detections")
    except SignhunterError:
        pass


_LAT = st.floats(-80.0, 80.0)
_LON = st.floats(-179.0, 179.0)
_HEADING = st.floats(0.0, 360.0, exclude_max=True)
_OFFSET = st.floats(0.5, 150.0)


@FAST
@given(
    _LAT,
    _LON,
    _HEADING,
    _OFFSET,
    st.floats(-40.0, 40.0),
    st.sampled_from(["spherical", "geodesic"]),
)
def test_offsets_round_trip_through_positions(lat, lon, heading, forward, left, method):
    """Camera-frame offset -> WGS 84 -> offset again, to a millimetre, for both transforms;
    and the point lies at the offset's distance."""
    plat, plon = offset_to_position(lat, lon, heading, forward, left, method)
    f2, l2 = position_to_offset(lat, lon, heading, plat, plon, method)
    assert abs(float(f2) - forward) < 1e-3 and abs(float(l2) - left) < 1e-3
    d = float(haversine_m(lat, lon, plat, plon))
    assert abs(d - np.hypot(forward, left)) < 0.01 * np.hypot(forward, left) + 0.01
