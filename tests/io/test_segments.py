from __future__ import annotations

from pathlib import Path

import pytest

from signhunter.errors import InputError
from signhunter.io import Problem, SegmentSource, Survey, find_segments, read_survey
from signhunter.schema import FRAMES
from signhunter.tables import to_arrow


def _names(sources):
    return [(s.name, s.kind) for s in sources]


def test_a_root_of_many_segments_at_any_depth(tmp_path, mk):
    root = tmp_path / "survey"
    for rel in ("route10", "route2", "2021/east/seg1"):
        mk.write_arts_track(root / rel, 2)
    mk.write_photo(root / "phone", "a.jpg", lat=55.7, lon=13.2)
    (root / ".hidden").mkdir()
    mk.write_photo(root / ".hidden", "a.jpg", lat=55.7, lon=13.2)
    sources = find_segments([root])
    assert _names(sources) == [
        ("2021/east/seg1", "arts"),
        ("phone", "exif"),
        ("route2", "arts"),
        ("route10", "arts"),
    ]
    assert sources[0].path == root / "2021" / "east" / "seg1"


def test_a_segment_given_itself_is_named_for_its_folder(tmp_path, mk):
    mk.write_arts_track(tmp_path / "seg_a", 1)
    assert _names(find_segments([tmp_path / "seg_a"])) == [("seg_a", "arts")]


def test_equal_names_are_lengthened_and_repeats_dropped(tmp_path, mk):
    mk.write_arts_track(tmp_path / "y2020" / "seg", 1)
    mk.write_arts_track(tmp_path / "y2021" / "seg", 1)
    sources = find_segments(
        [tmp_path / "y2020" / "seg", tmp_path / "y2021" / "seg", tmp_path / "y2021"]
    )
    assert [s.name for s in sources] == ["y2020/seg", "y2021/seg"]


@pytest.mark.parametrize("case", ["missing", "empty", "file", "nothing"])
def test_unusable_paths_raise_one_line(tmp_path, case):
    path = tmp_path / "p"
    if case == "empty":
        path.mkdir()
    elif case == "file":
        path.write_text("x")
    elif case == "nothing":
        (path / "sub").mkdir(parents=True)
        (path / "sub" / "notes.txt").write_text("x")
    with pytest.raises(InputError) as exc:
        find_segments([path])
    msg = str(exc.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg
    if case in ("empty", "nothing"):
        assert "no segments found" in msg and "expected" in msg
    with pytest.raises(InputError):
        read_survey([path])


def test_read_survey_joins_segments(tmp_path, mk, lund):
    root = tmp_path / "arts"
    mk.write_arts_track(root / "s1", 3, objects={1: [mk.sign(sign_id="A")]})
    mk.write_arts_track(root / "s2", 2, objects={0: [mk.sign(sign_id="A"), mk.sign(sign_id="B")]})
    (root / "s2" / "JPEGImages" / "000001.jpg").unlink()
    survey = read_survey([root, lund])
    assert isinstance(survey, Survey)
    assert [s.name for s in survey.segments] == ["s1", "s2", "opensfm-lund"]
    assert len(survey.frames) == 3 + 1 + 29
    assert list(survey.annotations["sign_id"]) == ["A", "A", "B"]
    assert survey.problems == [
        Problem(
            str(root / "s2" / "Annotations" / "000001.xml"),
            survey.problems[0].message,
            "missing-image",
            "frame",
        )
    ]
    for seg, image in survey.frames[["segment", "image"]].itertuples(index=False):
        assert (survey.roots[seg] / image).is_file()
    to_arrow(survey.frames, "frames")
    to_arrow(survey.annotations, "annotations")


def test_an_empty_segment_is_kept_and_reported(tmp_path, mk):
    seg = tmp_path / "seg"
    (seg / "Annotations").mkdir(parents=True)
    (seg / "JPEGImages").mkdir()
    survey = read_survey([seg])
    assert [s.name for s in survey.segments] == ["seg"] and len(survey.frames) == 0
    assert [(p.kind, p.path) for p in survey.problems] == [("empty-segment", str(seg))]
    assert list(survey.frames.columns)[:8] == FRAMES.names


def test_read_survey_takes_sources_and_reports_progress(tmp_path, mk):
    mk.write_arts_track(tmp_path / "a", 1)
    mk.write_arts_track(tmp_path / "b", 1)
    sources = find_segments([tmp_path])
    seen = []
    survey = read_survey(sources, progress=lambda s, i, n: seen.append((s.name, i, n)))
    assert seen == [("a", 1, 2), ("b", 2, 2)]
    assert survey.segments == sources and isinstance(sources[0], SegmentSource)
    assert isinstance(survey.roots["a"], Path)


def test_segment_folders_one_rule_for_loading_and_sizing(tmp_path):
    """--data as the root of segments or as one segment folder: the image loader and the
    size reader find the same folder (the sizes were 0 with a segment folder)."""
    import pandas as pd
    from detect_world import H, W, write_world

    from signhunter.io.segments import SegmentFolders
    from signhunter.track.images import image_loader, with_image_sizes

    write_world(tmp_path / "root", n_segments=2, n_frames=2)
    image = "JPEGImages/000000.jpg"
    df = pd.DataFrame({"segment": ["seg1"], "image": [image]})
    for data in (tmp_path / "root", tmp_path / "root" / "seg1"):
        assert SegmentFolders({}, data).get("seg1") == tmp_path / "root" / "seg1"
        load, known = image_loader({}, data)
        assert known and load("seg1", image).shape[:2] == (H, W)
        sized = with_image_sizes(df, {}, data)
        assert (sized["width"].iloc[0], sized["height"].iloc[0]) == (W, H)
    # without --data: the table's metadata, a relative folder taken from the base
    meta = {"seg1": "root/seg1"}
    assert SegmentFolders(meta, None, base=tmp_path).get("seg1") == tmp_path / "root" / "seg1"
    assert SegmentFolders(meta, None).get("seg9") is None and not SegmentFolders({}, None)
