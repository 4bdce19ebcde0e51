from __future__ import annotations

import math

import numpy as np
import pytest
from arts_builders import sign
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from signhunter.io.arts import read_arts_segment
from signhunter.io.arts_xml import FrameRejected, annotation_xml, parse_annotation_xml
from signhunter.io.trajectory import normalise_heading
from signhunter.tables import to_arrow

# the example of docs/inputs.md and the design notes, verbatim in structure
DESIGN_XML = """<annotation><folder/><filename>12000000005054.jpg</filename>
  <size><width>1920</width><height>1080</height><depth>3</depth></size>
  <Location><Latitude>44.1679</Latitude><Longitude>-73.2520</Longitude>
            <Altitude>0</Altitude><Cam_DOM>187.5</Cam_DOM></Location>
  <object><id>D3-1_44.16791_-73.25204</id><name>D3-1</name><truncated>0</truncated>
    <difficult>0</difficult>
    <location><latitude>44.16791</latitude><longitude>-73.25204</longitude></location>
    <bndbox><xmin>1210</xmin><ymin>402</ymin><xmax>1262</xmax><ymax>455</ymax></bndbox>
    <attributes><assembly>False</assembly><side>Right</side></attributes></object>
</annotation>"""


def _xml(
    location="<Location><Latitude>44.1</Latitude><Longitude>-73.2</Longitude>"
    "<Cam_DOM>90</Cam_DOM></Location>",
    objects="",
    size=(64, 48),
) -> str:
    size_xml = f"<size><width>{size[0]}</width><height>{size[1]}</height></size>" if size else ""
    return f"<annotation><filename>x.jpg</filename>{size_xml}{location}{objects}</annotation>"


def _obj(
    id_="<id>S_1_2</id>",
    name="<name>R1-1</name>",
    loc="<location><latitude>44.1001</latitude><longitude>-73.2001</longitude></location>",
    box=(11, 6, 30, 25),
    side="Right",
    assembly="False",
) -> str:
    box_xml = (
        "<bndbox>"
        + "".join(
            f"<{t}>{v}</{t}>" for t, v in zip(("xmin", "ymin", "xmax", "ymax"), box, strict=False)
        )
        + "</bndbox>"
        if box is not None
        else ""
    )
    return (
        f"<object>{id_}{name}{loc}{box_xml}<attributes><assembly>{assembly}</assembly>"
        f"<side>{side}</side></attributes></object>"
    )


def test_design_example_reads_every_field():
    ann = parse_annotation_xml(DESIGN_XML.encode(), "a.xml")
    assert (ann.camera_lat, ann.camera_lon, ann.camera_heading) == (44.1679, -73.2520, 187.5)
    assert (ann.width, ann.height, ann.filename) == (1920, 1080, "12000000005054.jpg")
    (o,) = ann.objects
    assert (o.sign_id, o.label, o.lat, o.lon) == (
        "D3-1_44.16791_-73.25204",
        "D3-1",
        44.16791,
        -73.25204,
    )
    # VOC 1-based inclusive -> 0-based edges: x1 = xmin - 1, x2 = xmax
    assert (o.x1, o.y1, o.x2, o.y2) == (1210 - 1, 402 - 1, 1262, 455)
    assert (o.side, o.side_raw, o.assembly) == ("right", "Right", False)
    assert ann.problems == []


def test_camera_and_sign_positions_never_mix_even_with_objects_first():
    # the object (lower-case <location>) comes before the camera's <Location>
    doc = (
        "<annotation>"
        + _obj(loc="<location><latitude>10.5</latitude><longitude>20.5</longitude></location>")
        + "<Location><Latitude>11.25</Latitude><Longitude>21.25</Longitude>"
        "<Cam_DOM>5</Cam_DOM></Location></annotation>"
    )
    ann = parse_annotation_xml(doc.encode(), "a.xml", (64, 48))
    assert (ann.camera_lat, ann.camera_lon) == (11.25, 21.25)
    assert (ann.objects[0].lat, ann.objects[0].lon) == (10.5, 20.5)


def test_a_lower_case_camera_location_is_not_the_camera():
    doc = _xml(
        location="<location><latitude>44.1</latitude><longitude>-73.2</longitude></location>"
    )
    with pytest.raises(FrameRejected) as exc:
        parse_annotation_xml(doc.encode(), "a.xml")
    assert exc.value.problem.kind == "missing-location"


def test_a_capitalised_sign_location_is_a_missing_sign_position():
    obj = _obj(loc="<Location><Latitude>44.1</Latitude><Longitude>-73.2</Longitude></Location>")
    ann = parse_annotation_xml(_xml(objects=obj).encode(), "a.xml")
    assert ann.objects == []
    assert [p.kind for p in ann.problems] == ["bad-sign-position"]


def test_numeric_prefixed_ids_are_distinct_signs_of_one_assembly():
    objs = "".join(
        _obj(id_=f"<id>{k}_D1-1_44.1001_-73.2001</id>", name="<name>D1-1</name>", assembly="True")
        for k in (0, 1, 2)
    )
    ann = parse_annotation_xml(_xml(objects=objs).encode(), "a.xml")
    assert [o.sign_id for o in ann.objects] == [f"{k}_D1-1_44.1001_-73.2001" for k in (0, 1, 2)]
    assert all(o.assembly for o in ann.objects)


@pytest.mark.parametrize(
    ("raw", "side"),
    [
        ("Left", "left"),
        ("RIGHT", "right"),
        ("right", "right"),
        ("Median", "unknown"),
        ("Overhead", "unknown"),
        ("", "unknown"),
    ],
)
def test_side_values(raw, side):
    ann = parse_annotation_xml(_xml(objects=_obj(side=raw)).encode(), "a.xml")
    assert (ann.objects[0].side, ann.objects[0].side_raw) == (side, raw)
    assert ann.problems == []


@pytest.mark.parametrize(
    ("raw", "value"),
    [("True", True), ("false", False), ("1", True), ("0", False), ("YES", True), ("no", False)],
)
def test_assembly_text(raw, value):
    ann = parse_annotation_xml(_xml(objects=_obj(assembly=raw)).encode(), "a.xml")
    assert ann.objects[0].assembly is value
    assert ann.problems == []


def test_assembly_other_text_is_false_and_a_problem():
    ann = parse_annotation_xml(_xml(objects=_obj(assembly="maybe")).encode(), "a.xml")
    assert ann.objects[0].assembly is False
    assert [p.kind for p in ann.problems] == ["bad-assembly"]


def test_one_pixel_box_is_valid_and_reversed_box_is_not():
    ann = parse_annotation_xml(_xml(objects=_obj(box=(5, 5, 5, 5))).encode(), "a.xml")
    o = ann.objects[0]
    assert (o.x2 - o.x1, o.y2 - o.y1) == (1.0, 1.0)
    ann = parse_annotation_xml(_xml(objects=_obj(box=(9, 5, 7, 8))).encode(), "a.xml")
    assert ann.objects == [] and [p.kind for p in ann.problems] == ["bad-box"]


@pytest.mark.parametrize("box", [("a", 1, 5, 5), (1, 1, "nan", 5), None])
def test_non_numeric_or_missing_box(box):
    ann = parse_annotation_xml(_xml(objects=_obj(box=box)).encode(), "a.xml")
    assert ann.objects == [] and [p.kind for p in ann.problems] == ["bad-box"]


def test_box_outside_image_is_dropped_and_partly_outside_is_clipped():
    objs = _obj(id_="<id>out</id>", box=(70, 5, 90, 20)) + _obj(
        id_="<id>part</id>", box=(0, 40, 70, 60)
    )
    ann = parse_annotation_xml(_xml(objects=objs).encode(), "a.xml", (64, 48))
    assert [p.kind for p in ann.problems] == ["bad-box", "box-clipped"]
    (o,) = ann.objects
    assert (o.sign_id, o.x1, o.y1, o.x2, o.y2) == ("part", 0.0, 39.0, 64.0, 48.0)


@pytest.mark.parametrize(
    "loc",
    [
        "<location><latitude>nan</latitude><longitude>-73.2</longitude></location>",
        "<location><latitude>95</latitude><longitude>-73.2</longitude></location>",
        "<location><latitude>44.1</latitude><longitude>-181</longitude></location>",
        "<location><latitude>x</latitude><longitude>-73.2</longitude></location>",
        "<location><latitude>44.1</latitude></location>",
        "",
    ],
)
def test_bad_sign_position_drops_only_that_object(loc):
    objs = _obj(id_="<id>bad</id>", loc=loc) + _obj(id_="<id>good</id>")
    ann = parse_annotation_xml(_xml(objects=objs).encode(), "a.xml")
    assert [o.sign_id for o in ann.objects] == ["good"]
    assert [p.kind for p in ann.problems] == ["bad-sign-position"]


def test_missing_id_is_derived_from_class_and_position_and_reported():
    ann = parse_annotation_xml(_xml(objects=_obj(id_="")).encode(), "a.xml")
    assert ann.objects[0].sign_id == "R1-1_44.1001_-73.2001"
    assert [p.kind for p in ann.problems] == ["missing-id"]


def test_duplicate_id_in_one_image_keeps_the_first():
    objs = _obj(box=(1, 1, 10, 10)) + _obj(box=(20, 20, 30, 30))
    ann = parse_annotation_xml(_xml(objects=objs).encode(), "a.xml")
    assert [(o.sign_id, o.x1) for o in ann.objects] == [("S_1_2", 0.0)]
    assert [p.kind for p in ann.problems] == ["duplicate-id"]


@pytest.mark.parametrize(
    ("doc", "kind"),
    [
        ("<annotation><filename>x", "bad-xml"),
        ("", "bad-xml"),
        ("<voc/>", "bad-xml"),
        (_xml(location=""), "missing-location"),
        (_xml(location="<Location><Altitude>0</Altitude></Location>"), "missing-location"),
        (
            _xml(
                location="<Location><Latitude>nan</Latitude><Longitude>1</Longitude>"
                "<Cam_DOM>0</Cam_DOM></Location>"
            ),
            "bad-coordinate",
        ),
        (
            _xml(
                location="<Location><Latitude>90.5</Latitude><Longitude>1</Longitude>"
                "<Cam_DOM>0</Cam_DOM></Location>"
            ),
            "bad-coordinate",
        ),
        (
            _xml(
                location="<Location><Latitude>1</Latitude><Longitude>180.01</Longitude>"
                "<Cam_DOM>0</Cam_DOM></Location>"
            ),
            "bad-coordinate",
        ),
        (
            _xml(
                location="<Location><Latitude>1</Latitude><Longitude>2</Longitude>"
                "<Cam_DOM>NaN</Cam_DOM></Location>"
            ),
            "bad-coordinate",
        ),
        (
            _xml(
                location="<Location><Latitude>1</Latitude><Longitude>2</Longitude>"
                "<Cam_DOM>400</Cam_DOM></Location>"
            ),
            "bad-coordinate",
        ),
        (
            _xml(
                location="<Location><Latitude>0</Latitude><Longitude>0</Longitude>"
                "<Cam_DOM>10</Cam_DOM></Location>"
            ),
            "bad-coordinate",
        ),
        (
            _xml(location="<Location><Latitude>1</Latitude><Cam_DOM>10</Cam_DOM></Location>"),
            "bad-coordinate",
        ),
    ],
)
def test_frame_level_rejections(doc, kind):
    with pytest.raises(FrameRejected) as exc:
        parse_annotation_xml(doc.encode(), "seg/Annotations/x.xml")
    assert exc.value.problem.kind == kind
    assert exc.value.problem.path == "seg/Annotations/x.xml"


def test_entity_expansion_is_refused():
    bomb = (
        '<?xml version="1.0"?><!DOCTYPE a [<!ENTITY x "xxxxxxxxxx">'
        '<!ENTITY y "&x;&x;&x;&x;&x;&x;&x;&x;">]><annotation>&y;</annotation>'
    )
    with pytest.raises(FrameRejected) as exc:
        parse_annotation_xml(bomb.encode(), "bomb.xml")
    assert exc.value.problem.kind == "bad-xml"


@pytest.mark.parametrize(
    ("raw", "expected"),
    [(-90.0, 270.0), (360.0, 0.0), (0.0, 0.0), (-360.0, 0.0), (359.9999999999, 0.0)],
)
def test_heading_normalised_to_0_360(raw, expected):
    assert normalise_heading(raw) == expected


# --------------------------------------------------------------------------- segments


def test_segment_frame_numbers_are_natural_order_with_gaps(tmp_path, mk):
    seg = tmp_path / "seg"
    for stem in ("img10", "img2", "img1", "img3"):
        mk.write_arts_frame(seg, stem, lat=44.1 + int(stem[3:]) * 1e-4)
    (seg / "Annotations" / "img3.xml").write_text("<annotation>")  # breaks frame 2
    frames, ann, problems = read_arts_segment(seg, "seg")
    assert list(frames["image"]) == [
        "JPEGImages/img1.jpg",
        "JPEGImages/img2.jpg",
        "JPEGImages/img10.jpg",
    ]
    assert list(frames["frame"]) == [0, 1, 3]
    assert [(p.kind, p.skips) for p in problems] == [("bad-xml", "frame")]
    assert problems[0].path == str(seg / "Annotations" / "img3.xml")
    assert len(ann) == 0
    to_arrow(frames, "frames")  # the declared schema holds


def test_annotations_carry_the_frame_pose(tmp_path, mk):
    seg = tmp_path / "seg"
    mk.write_arts_frame(
        seg,
        "a",
        lat=44.5,
        lon=-73.5,
        heading=12.5,
        objects=[mk.sign(sign_id="0_X"), mk.sign(sign_id="1_X", side="Median")],
    )
    frames, ann, problems = read_arts_segment(seg, "seg")
    assert problems == []
    assert list(ann["sign_id"]) == ["0_X", "1_X"]
    assert list(ann["side"]) == ["right", "unknown"] and list(ann["side_raw"]) == [
        "Right",
        "Median",
    ]
    row = ann.iloc[0]
    assert (row.segment, row.image, row.frame, row.camera_lat, row.camera_lon) == (
        "seg",
        "JPEGImages/a.jpg",
        0,
        44.5,
        -73.5,
    )
    assert (row.camera_heading, row.width, row.height) == (12.5, mk.W, mk.H)
    to_arrow(ann, "annotations")


def test_missing_image_and_missing_xml(tmp_path, mk):
    seg = tmp_path / "seg"
    mk.write_arts_track(seg, 4)
    (seg / "JPEGImages" / "000001.jpg").unlink()
    (seg / "Annotations" / "000002.xml").unlink()
    frames, _, problems = read_arts_segment(seg, "seg")
    assert list(frames["frame"]) == [0, 3]
    assert [(p.kind, p.path) for p in problems] == [
        ("missing-image", str(seg / "Annotations" / "000001.xml")),
        ("missing-xml", str(seg / "JPEGImages" / "000002.jpg")),
    ]


def test_corrupt_and_truncated_images(tmp_path, mk):
    seg = tmp_path / "seg"
    mk.write_arts_track(seg, 4)
    (seg / "JPEGImages" / "000001.jpg").write_bytes(b"\xff\xd8 this is not a jpeg")
    good = (seg / "JPEGImages" / "000002.jpg").read_bytes()
    cut = good.rfind(b"\xff\xda") + 20  # inside the scan: the header is whole, the pixels not
    (seg / "JPEGImages" / "000002.jpg").write_bytes(good[:cut])
    frames, _, problems = read_arts_segment(seg, "seg")
    # without verification only the header is read: the truncated file still has one
    assert list(frames["frame"]) == [0, 2, 3]
    assert [p.kind for p in problems] == ["corrupt-image"]
    frames, _, problems = read_arts_segment(seg, "seg", verify_images=True)
    assert list(frames["frame"]) == [0, 3]
    assert [(p.kind, p.path) for p in problems] == [
        ("corrupt-image", str(seg / "JPEGImages" / "000001.jpg")),
        ("corrupt-image", str(seg / "JPEGImages" / "000002.jpg")),
    ]


@pytest.mark.parametrize(
    "bad",
    [
        "<Latitude>nan</Latitude><Longitude>-73.2</Longitude>",
        "<Latitude>91</Latitude><Longitude>-73.2</Longitude>",
        "<Latitude>44.1</Latitude><Longitude>190</Longitude>",
    ],
)
def test_bad_camera_coordinates_skip_only_that_frame(tmp_path, mk, bad):
    seg = tmp_path / "seg"
    mk.write_arts_track(seg, 3)
    mk.write_arts_frame(
        seg, "000001", xml=_xml(location=f"<Location>{bad}<Cam_DOM>0</Cam_DOM></Location>")
    )
    frames, _, problems = read_arts_segment(seg, "seg")
    assert list(frames["frame"]) == [0, 2]
    assert [p.kind for p in problems] == ["bad-coordinate"]


def test_missing_cam_dom_takes_the_trajectory_bearing(tmp_path, mk):
    seg = tmp_path / "seg"
    mk.write_arts_track(seg, 3)  # heading north
    mk.write_arts_frame(
        seg,
        "000001",
        xml=_xml(
            location="<Location><Latitude>44.1001</Latitude><Longitude>-73.2</Longitude></Location>"
        ),
    )
    frames, _, problems = read_arts_segment(seg, "seg")
    assert list(frames["heading_source"]) == ["xml", "trajectory", "xml"]
    assert frames["camera_heading"].iloc[1] == pytest.approx(0.0, abs=1e-6)
    assert [p.kind for p in problems] == ["no-heading"]


def test_size_from_header_when_absent_and_mismatch_reported(tmp_path, mk):
    seg = tmp_path / "seg"
    mk.write_arts_frame(seg, "a", xml=_xml(size=None))
    mk.write_arts_frame(seg, "b", xml=_xml(size=(1920, 1080)))
    frames, _, problems = read_arts_segment(seg, "seg")
    assert list(zip(frames["width"], frames["height"], strict=False)) == [
        (mk.W, mk.H),
        (mk.W, mk.H),
    ]
    assert [p.kind for p in problems] == ["size-mismatch"]


def test_a_bad_object_never_costs_its_frame(tmp_path, mk):
    seg = tmp_path / "seg"
    mk.write_arts_frame(
        seg,
        "a",
        xml=_xml(objects=_obj(id_="<id>g</id>") + _obj(id_="<id>b</id>", box=(1, 1, "?", 4))),
    )
    frames, ann, problems = read_arts_segment(seg, "seg")
    assert len(frames) == 1 and list(ann["sign_id"]) == ["g"]
    assert [(p.kind, p.skips) for p in problems] == [("bad-box", "object")]


# --------------------------------------------------------------------------- writer


def test_writer_rounds_boxes_to_pixel_edges_and_keeps_one_pixel():
    objs = [
        dict(sign_id="a", label="L", x1=10.4, y1=3.6, x2=20.6, y2=9.2, lat=1.0, lon=2.0),
        dict(sign_id="b", label="L", x1=5.2, y1=5.2, x2=5.3, y2=5.4, lat=1.0, lon=2.0),
    ]
    ann = parse_annotation_xml(annotation_xml("f.jpg", 64, 48, 1.5, 2.5, 3.0, objs), "f.xml")
    a, b = ann.objects
    assert (a.x1, a.y1, a.x2, a.y2) == (10.0, 4.0, 21.0, 9.0)
    assert (b.x1, b.y1, b.x2, b.y2) == (5.0, 5.0, 6.0, 6.0)  # at least one pixel
    assert (a.side, a.assembly) == ("unknown", False)  # the defaults


_text = st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZabcxyz0123456789_-.", min_size=1, max_size=24)
_f32_heading = st.floats(0.0, 360.0, exclude_max=True, width=32)


@st.composite
def _frame(draw):
    width = draw(st.integers(2, 4000))
    height = draw(st.integers(2, 3000))
    objs = []
    for i in range(draw(st.integers(0, 5))):
        x1 = draw(st.integers(0, width - 1))
        y1 = draw(st.integers(0, height - 1))
        objs.append(
            dict(
                sign_id=f"{i}_{draw(_text)}",  # distinct within the image
                label=draw(_text),
                x1=float(x1),
                y1=float(y1),
                x2=float(draw(st.integers(x1 + 1, width))),
                y2=float(draw(st.integers(y1 + 1, height))),
                lat=draw(st.floats(-90, 90)),
                lon=draw(st.floats(-180, 180)),
                side=draw(st.sampled_from(["left", "right", "unknown"])),
                assembly=draw(st.booleans()),
            )
        )
    lat = draw(st.floats(-90, 90).filter(lambda v: v != 0.0))
    return dict(
        filename=draw(_text) + ".jpg",
        width=width,
        height=height,
        camera_lat=lat,
        camera_lon=draw(st.floats(-180, 180)),
        camera_heading=draw(_f32_heading),
        objects=objs,
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_frame())
def test_xml_round_trip_is_exact(frame):
    ann = parse_annotation_xml(annotation_xml(**frame), "f.xml")
    assert ann.problems == []
    assert (ann.filename, ann.width, ann.height) == (
        frame["filename"],
        frame["width"],
        frame["height"],
    )
    assert (ann.camera_lat, ann.camera_lon) == (frame["camera_lat"], frame["camera_lon"])
    assert np.float32(ann.camera_heading) == np.float32(frame["camera_heading"])
    keys = sign().keys()  # the fields a sign is written with
    got = [{k: getattr(o, k) for k in keys} for o in ann.objects]
    assert got == frame["objects"]
    assert all(math.isfinite(o.lat) for o in ann.objects)


def test_duplicate_stem_and_missing_label(tmp_path, mk):
    seg = tmp_path / "seg"
    mk.write_arts_frame(seg, "a", xml=_xml(objects=_obj(name="")))
    (seg / "JPEGImages" / "a.png").write_bytes(b"whatever")
    frames, ann, problems = read_arts_segment(seg, "seg")
    assert list(frames["image"]) == ["JPEGImages/a.jpg"] and len(ann) == 0
    assert [(p.kind, p.path) for p in problems] == [
        ("duplicate-stem", str(seg / "JPEGImages" / "a.png")),
        ("missing-label", str(seg / "Annotations" / "a.xml")),
    ]


def test_round_trip_through_a_segment_on_disk(tmp_path, mk):
    objs = [
        mk.sign(
            sign_id="0_X",
            box=(3, 4, 40, 44),
            lat=44.123456789012,
            lon=-73.98765432101,
            side="left",
            assembly=True,
        )
    ]
    heading = float(np.float32(271.3))
    mk.write_arts_frame(tmp_path / "s", "f", lat=44.12, lon=-73.98, heading=heading, objects=objs)
    frames, ann, problems = read_arts_segment(tmp_path / "s", "s")
    assert problems == []
    row = ann.iloc[0]
    assert (row.x1, row.y1, row.x2, row.y2) == (3.0, 4.0, 40.0, 44.0)
    assert (row.lat, row.lon) == (44.123456789012, -73.98765432101)
    assert (row.camera_lat, row.camera_lon, row.camera_heading) == (
        44.12,
        -73.98,
        np.float32(heading),
    )
    assert (row.side, row.assembly) == ("left", True)


def test_location_none_is_a_box_only_object_and_round_trips():
    from signhunter.io.arts_xml import annotation_xml

    objs = _obj(id_="<id>photo#0</id>", loc="<location>none</location>") + _obj()
    ann = parse_annotation_xml(_xml(objects=objs).encode(), "a.xml")
    assert [(o.sign_id, o.lat, o.lon) for o in ann.objects] == [
        ("photo#0", None, None),
        ("S_1_2", 44.1001, -73.2001),
    ]
    assert ann.problems == []
    o = {
        "sign_id": "p#1",
        "label": "gtsdb-14",
        "x1": 1,
        "y1": 2,
        "x2": 9,
        "y2": 12,
        "lat": None,
        "lon": None,
    }
    back = parse_annotation_xml(annotation_xml("x.jpg", 64, 48, 44.1, -73.2, 90.0, [o]), "b.xml")
    assert [(b.sign_id, b.lat, b.x1, b.x2) for b in back.objects] == [("p#1", None, 1.0, 9.0)]


def test_an_empty_location_is_still_a_bad_sign_position():
    ann = parse_annotation_xml(_xml(objects=_obj(loc="<location></location>")).encode(), "a.xml")
    assert ann.objects == [] and [p.kind for p in ann.problems] == ["bad-sign-position"]


def test_two_different_annotation_files_for_one_frame_skip_it(tmp_path, mk):
    """``b.xml`` and ``b.XML`` (another frame's pose in one of them): the frame is skipped and
    named, never read with a guessed pose; two identical copies are one file."""

    def at(lat):
        return _xml(f"<Location><Latitude>{lat}</Latitude><Longitude>-73.2</Longitude>"
                    "<Cam_DOM>90</Cam_DOM></Location>")  # fmt: skip

    seg = tmp_path / "seg"
    mk.write_arts_frame(seg, "a", xml=at(44.0))
    mk.write_arts_frame(seg, "b", xml=at(44.001))
    (seg / "Annotations" / "b.XML").write_text(at(44.5))
    frames, _, problems = read_arts_segment(seg, "seg")
    assert list(frames["image"]) == ["JPEGImages/a.jpg"]
    dup = [p for p in problems if p.kind == "duplicate-xml"]
    assert len(dup) == 1 and "b.XML" in dup[0].message and "b.xml" in dup[0].message
    (seg / "Annotations" / "b.XML").write_bytes((seg / "Annotations" / "b.xml").read_bytes())
    frames, _, problems = read_arts_segment(seg, "seg")
    assert len(frames) == 2 and not [p for p in problems if p.kind == "duplicate-xml"]
