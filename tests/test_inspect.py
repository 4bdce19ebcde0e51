from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from arts_builders import sign

from signhunter.geo import haversine_m
from signhunter.inspect import frame_spacing, summarise
from signhunter.io import Problem, SegmentSource, Survey
from signhunter.io.rows import annotations_frame, frames_frame


def _frame(seg, i, lat, lon=13.2):
    """The frame columns of frame ``i`` of segment ``seg`` (a 10 x 10 image)."""
    return dict(
        segment=seg,
        image=f"{i}.jpg",
        frame=i,
        camera_lat=lat,
        camera_lon=lon,
        camera_heading=0.0,
        width=10,
        height=10,
    )


def _frames(seg, lats, lon=13.2, source="xml"):
    return [dict(_frame(seg, i, lat, lon), heading_source=source) for i, lat in enumerate(lats)]


def _ann(seg, sign_id, label, side_raw, assembly, frame=0):
    side = side_raw.lower() if side_raw.lower() in ("left", "right") else "unknown"
    obj = sign(sign_id, label, (0.0, 0.0, 1.0, 1.0), 55.0, 13.2, side, assembly)
    return dict(_frame(seg, frame, 55.0), **obj, side_raw=side_raw)


def _survey():
    frames = frames_frame(
        _frames("a", [55.0, 55.0001, 55.0003]) + _frames("b", [56.0, 56.0002], source="trajectory")
    )
    ann = annotations_frame(
        [
            _ann("a", "0_D1-1_x", "D1-1", "Right", True),
            _ann("a", "1_D1-1_x", "D1-1", "Right", True),
            _ann("a", "0_D1-1_x", "D1-1", "Right", True, frame=1),
            _ann("a", "S", "R1-1", "Median", False),
            _ann("b", "S", "R1-1", "left", False),  # same id, other segment: another sign
        ]
    )
    problems = [
        Problem("a/x.xml", "bad", "bad-xml", "frame"),
        Problem("a/y.xml", "box", "bad-box", "object"),
        Problem("a/y.xml", "box again", "bad-box", "object"),
        Problem("b", "note", "magnetic-heading"),
    ]
    segs = [SegmentSource("a", "a", "arts"), SegmentSource("b", "b", "exif")]
    return Survey(segs, {"a": "a", "b": "b"}, frames, ann, problems)


def test_summary_counts():
    s = summarise(_survey())
    assert (s.segments, s.frames, s.annotations) == (2, 5, 5)
    assert s.segment_kinds == (("arts", 1), ("exif", 1))
    assert s.heading_sources == (("xml", 3), ("trajectory", 2))
    assert s.signs == 4  # (a, 0_D1-1_x), (a, 1_D1-1_x), (a, S), (b, S)
    assert (s.classes, s.top_classes) == (2, (("D1-1", 3), ("R1-1", 2)))
    assert s.side_values == (("Right", 3), ("Median", 1), ("left", 1))
    assert (s.assembly_annotations, s.assembly_signs, s.prefixed_groups) == (3, 2, 1)
    assert (s.frames_skipped, s.objects_skipped, s.problems) == (1, 2, 4)
    assert s.problems_by_kind == (("bad-box", 2), ("bad-xml", 1), ("magnetic-heading", 1))
    assert s.bad_files == (("a/x.xml", "bad", 1), ("a/y.xml", "box", 2), ("b", "note", 1))
    assert (s.extent.lat_min, s.extent.lat_max) == (55.0, 56.0002)
    assert not s.ok


def test_spacing_is_haversine_within_segments():
    gaps = frame_spacing(_survey().frames)
    step = haversine_m(55.0, 13.2, 55.0001, 13.2)
    # a: 1 step then 2 steps; b: 2 steps; never across segments (55.0003 -> 56.0)
    np.testing.assert_allclose(
        sorted(gaps), sorted([step, 2 * step, haversine_m(56.0, 13.2, 56.0002, 13.2)]), rtol=1e-6
    )
    s = summarise(_survey())
    assert s.spacing.n == 3 and s.spacing.max == pytest.approx(gaps.max())
    assert s.spacing.median == pytest.approx(np.median(gaps))


def test_empty_survey():
    s = summarise(Survey([], {}, frames_frame([]), annotations_frame([]), []))
    assert (s.frames, s.signs, s.extent, s.spacing, s.ok) == (0, 0, None, None, True)
    assert isinstance(frames_frame([]), pd.DataFrame)
