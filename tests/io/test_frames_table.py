"""Frames tables (CSV / Parquet) as segments: rows, bad rows as counted problems, roots."""

from __future__ import annotations

import io

import pandas as pd
import pytest
from PIL import Image

from signhunter.errors import InputError
from signhunter.io.frames_table import parse_time, read_frames_table_segment
from signhunter.io.problems import SKIPS_FRAME, SKIPS_NOTHING
from signhunter.io.segments import SegmentFolders, find_segments, read_survey


def jpeg_bytes(width: int = 64, height: int = 48) -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", (width, height), (200, 30, 30)).save(buf, "JPEG")
    return buf.getvalue()


def _images(folder, names, size=(64, 48)):
    (folder / "img").mkdir(parents=True, exist_ok=True)
    for n in names:
        (folder / "img" / n).write_bytes(jpeg_bytes(*size))


def _csv(path, rows, header="image,lat,lon,heading,time"):
    path.write_text(header + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


def test_good_rows_become_frames_ordered_by_time(tmp_path):
    _images(tmp_path, ["a.jpg", "b.jpg", "c.jpg"], size=(80, 60))
    table = _csv(
        tmp_path / "drive.csv",
        [
            ("img/b.jpg", 44.0001, -73.0, 360.0, "2024-05-01T10:00:01Z"),
            ("img/a.jpg", 44.0, -73.0, -90, "2024-05-01T10:00:00Z"),
            ("img/c.jpg", 44.0002, -73.0, 12.5, "2024-05-01T10:00:02+00:00"),
        ],
    )
    frames, anns, problems = read_frames_table_segment(table, "drive")
    assert problems == [] and anns.empty
    assert list(frames["image"]) == ["img/a.jpg", "img/b.jpg", "img/c.jpg"]
    assert list(frames["frame"]) == [0, 1, 2]
    assert list(frames["camera_heading"]) == [270.0, 0.0, 12.5]  # normalised to [0, 360)
    assert list(frames["camera_lat"]) == [44.0, 44.0001, 44.0002]
    assert (frames["width"] == 80).all() and (frames["height"] == 60).all()
    assert (frames["heading_source"] == "table").all() and (frames["segment"] == "drive").all()


def test_a_skipped_row_keeps_the_time_order_and_its_gap(tmp_path):
    """Rows c (t 2), a (t 0), a missing image (t 3), b (t 1): frames a, b, c as 0, 1, 2; the
    missing one was frame 3 and is a counted problem, not a reason to drop the order."""
    _images(tmp_path, ["a.jpg", "b.jpg", "c.jpg"])
    table = _csv(
        tmp_path / "t.csv",
        [
            ("img/c.jpg", 44.0002, -73.0, 0, 2),
            ("img/a.jpg", 44.0, -73.0, 0, 0),
            ("img/missing.jpg", 44.0003, -73.0, 0, 3),
            ("img/b.jpg", 44.0001, -73.0, 0, 1),
        ],
    )
    frames, _, problems = read_frames_table_segment(table, "t")
    assert list(frames["image"]) == ["img/a.jpg", "img/b.jpg", "img/c.jpg"]
    assert list(frames["frame"]) == [0, 1, 2]
    assert [p.kind for p in problems] == ["missing-image"]


def test_without_time_the_table_order_is_kept(tmp_path):
    _images(tmp_path, ["b.jpg", "a.jpg"])
    table = _csv(
        tmp_path / "t.csv",
        [("img/b.jpg", 44.0, -73.0, 0), ("img/a.jpg", 44.1, -73.0, 0)],
        "IMAGE, Lat ,lon,Heading",
    )
    frames, _, problems = read_frames_table_segment(table, "t")
    assert problems == [] and list(frames["image"]) == ["img/b.jpg", "img/a.jpg"]


def test_bad_rows_are_counted_problems_naming_file_and_row(tmp_path):
    _images(tmp_path, ["a.jpg", "b.jpg", "c.jpg", "d.jpg", "e.jpg"])
    (tmp_path / "img" / "e.jpg").write_bytes(b"not a jpeg")
    table = _csv(
        tmp_path / "t.csv",
        [
            ("img/a.jpg", 44.0, -73.0, 0, 0),  # good
            ("img/missing.jpg", 44.0, -73.0, 0, 1),  # no such image
            ("img/b.jpg", 95.0, -73.0, 0, 2),  # latitude out of range
            ("img/c.jpg", 44.0, -73.0, "nan", 3),  # non-finite heading
            ("img/d.jpg", "", -73.0, 0, 4),  # no lat
            ("img/e.jpg", 44.0, -73.0, 0, 5),  # corrupt image
            ("img/d.jpg", 44.0, -73.0, 5, "soon"),  # good, with an unreadable time
        ],
    )
    frames, _, problems = read_frames_table_segment(table, "t")
    assert list(frames["image"]) == ["img/a.jpg", "img/d.jpg"]
    assert list(frames["frame"]) == [0, 6]  # the bad rows leave gaps
    by_kind = {p.kind: p for p in problems}
    assert sorted(p.kind for p in problems) == [
        "bad-coordinate",
        "bad-coordinate",
        "bad-row",
        "bad-row",
        "corrupt-image",
        "missing-image",
    ]
    assert [p.skips for p in problems].count(SKIPS_FRAME) == 5
    missing = by_kind["missing-image"]
    assert missing.path == str(tmp_path / "img" / "missing.jpg")
    assert "row 2 of t.csv" in missing.message
    coords = [p for p in problems if p.kind == "bad-coordinate"]
    assert coords[0].path == str(table) and coords[0].message.startswith("row 3: position 95.0")
    assert coords[1].message.startswith("row 4: heading nan")
    rows = [p for p in problems if p.kind == "bad-row"]
    assert rows[0].message == "row 5: no lat; frame skipped"
    assert rows[1].skips == SKIPS_NOTHING and "row 7: time 'soon'" in rows[1].message


def test_a_missing_column_is_one_line_naming_expected_and_found(tmp_path):
    table = _csv(tmp_path / "t.csv", [("a.jpg", 1, 2)], "image,latitude,lon")
    with pytest.raises(InputError) as err:
        read_frames_table_segment(table, "t")
    text = str(err.value)
    assert text.startswith(str(table)) and "\n" not in text
    assert "without column(s) lat, heading" in text
    assert "expected image, lat, lon, heading[, time], found image, latitude, lon" in text


def test_parquet_table_and_folders_are_segments_with_their_roots(tmp_path):
    a = tmp_path / "survey" / "drive.frames"
    _images(a, ["x.jpg"])
    pd.DataFrame(
        {"image": ["img/x.jpg"], "lat": [44.0], "lon": [-73.0], "heading": [10.0]}
    ).to_parquet(a / "frames.parquet")
    b = tmp_path / "survey" / "other"
    _images(b, ["y.jpg"])
    _csv(b / "frames.csv", [("img/y.jpg", 44.0, -73.0, 0)], "image,lat,lon,heading")
    loose = tmp_path / "loose"
    _images(loose, ["z.jpg"])
    direct = _csv(loose / "list.csv", [("img/z.jpg", 44.0, -73.0, 0)], "image,lat,lon,heading")

    sources = find_segments([tmp_path / "survey", direct])
    assert [(s.name, s.kind) for s in sources] == [
        ("drive", "frames"),  # drive.frames/: the video's folder, named by the video's stem
        ("other", "frames"),
        ("list", "frames"),
    ]
    survey = read_survey(sources)
    assert survey.problems == [] and len(survey.frames) == 3
    assert survey.roots == {"drive": a, "other": b, "list": loose}
    for seg, image in zip(survey.frames["segment"], survey.frames["image"], strict=True):
        assert (survey.roots[seg] / image).is_file()
    # a later stage's --data finds the folder the images are relative to, not the file
    assert SegmentFolders(data=direct).get("list") == loose
    assert SegmentFolders(data=tmp_path / "survey").get("drive") == a


def test_a_frames_table_of_inspect_is_not_a_segment(tmp_path):
    from signhunter.tables import write_table

    seg = tmp_path / "photos"
    seg.mkdir()
    (seg / "p.jpg").write_bytes(jpeg_bytes())
    frames, _, _ = read_frames_table_segment(
        _csv(tmp_path / "t.csv", [], "image,lat,lon,heading"), "t"
    )
    write_table(frames, seg / "frames.parquet", "frames")  # inspect --frames frames.parquet
    assert [s.kind for s in find_segments([seg])] == ["exif"]


def test_a_video_given_where_no_video_is_read_says_so(tmp_path):
    video = tmp_path / "drive.mp4"
    video.write_bytes(b"\0" * 10)
    with pytest.raises(InputError, match="a video: give its GPS track"):
        find_segments([video])


def test_time_values():
    assert parse_time("12.5") == 12.5 and parse_time(3) == 3.0
    assert parse_time("1970-01-01T00:01:00Z") == 60.0
    assert parse_time("1970-01-01T01:00:00+01:00") == 0.0
    assert parse_time("1970-01-01 00:00:02") == 2.0  # no zone: UTC
    with pytest.raises(ValueError):
        parse_time("yesterday")
