"""The box-only readers (GTSDB, COCO, YOLO, Pascal VOC): each format's box convention against a
file written by hand, null positions, and bad input named, counted and nothing good lost."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from signhunter.io.segments import find_segments, read_survey

W, H = 40, 30


def _image(path, w=W, h=H):
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.full((h, w, 3), 128, np.uint8))


def _boxes(ann):
    return ann[["x1", "y1", "x2", "y2"]].to_numpy().tolist()


def test_gtsdb_inclusive_right_bottom_pixel_becomes_an_exclusive_edge(tmp_path):
    _image(tmp_path / "images" / "00000.jpg")
    _image(tmp_path / "images" / "00001.jpg")  # no line: a valid negative
    # the box covers columns 5..14 and rows 6..15 inclusive: 10 x 10 pixels
    (tmp_path / "gt.txt").write_text("00000.ppm;5;6;14;15;2\n")
    s = read_survey([tmp_path])
    assert [seg.kind for seg in s.segments] == ["gtsdb"]
    assert _boxes(s.annotations) == [[5.0, 6.0, 5.0 + 10, 6.0 + 10]]
    assert s.annotations["label"].tolist() == ["gtsdb-02"]
    assert s.annotations[["lat", "lon", "camera_lat"]].isna().all().all()
    assert len(s.frames) == 2 and s.frames["camera_lat"].isna().all()
    assert s.frames["image"].tolist() == ["images/00000.jpg", "images/00001.jpg"]
    assert s.problems == []


def test_gtsdb_bad_lines_are_named_counted_and_the_good_ones_kept(tmp_path):
    _image(tmp_path / "images" / "00000.jpg")
    (tmp_path / "gt.txt").write_text(
        "00000.ppm;5;6;14;15;2\n"
        "00000.ppm;5;6;14;15\n"  # five fields
        "00000.ppm;50;60;70;80;1\n"  # outside the 40 x 30 image
        "00009.ppm;1;1;4;4;1\n"  # no such image
    )
    s = read_survey([tmp_path])
    assert len(s.annotations) == 1
    kinds = sorted(p.kind for p in s.problems)
    assert kinds == ["bad-box", "bad-labels", "missing-image"]
    assert all(str(tmp_path / "gt.txt") in str(p) for p in s.problems)
    assert any("line 2: 5 fields, expected 6" in str(p) for p in s.problems)


def _coco(tmp_path, images, anns, cats=({"id": 1, "name": "stop"},)):
    doc = {"images": images, "annotations": anns, "categories": list(cats)}
    (tmp_path / "annotations.json").write_text(json.dumps(doc))


def test_coco_xywh_becomes_edges_and_crowds_are_ignore_boxes(tmp_path):
    _image(tmp_path / "images" / "a.jpg")
    _coco(
        tmp_path,
        [{"id": 1, "file_name": "a.jpg", "width": W, "height": H}],
        [
            {"id": 1, "image_id": 1, "category_id": 1, "bbox": [5, 6, 10, 10], "iscrowd": 0},
            {"id": 2, "image_id": 1, "category_id": 1, "bbox": [20, 2, 8, 4], "iscrowd": 1},
        ],
    )
    s = read_survey([tmp_path])
    assert [seg.kind for seg in s.segments] == ["coco"]
    assert _boxes(s.annotations) == [[5, 6, 5 + 10, 6 + 10], [20, 2, 20 + 8, 2 + 4]]
    assert s.annotations["ignore"].tolist() == [False, True]
    assert s.annotations["label"].tolist() == ["stop", "stop"]
    assert (s.roots[s.segments[0].name] / s.frames["image"][0]).is_file()


def test_coco_file_given_directly_and_a_missing_image_is_counted(tmp_path):
    _image(tmp_path / "a.jpg")
    _coco(
        tmp_path,
        [
            {"id": 1, "file_name": "a.jpg", "width": W, "height": H},
            {"id": 2, "file_name": "gone.jpg", "width": W, "height": H},
        ],
        [
            {"id": 1, "image_id": 1, "category_id": 1, "bbox": [1, 1, 4, 4]},
            {"id": 2, "image_id": 2, "category_id": 1, "bbox": [1, 1, 4, 4]},
            {"id": 3, "image_id": 1, "category_id": 7, "bbox": [1, 1, 4, 4]},
        ],
    )
    segs = find_segments([tmp_path / "annotations.json"])
    assert [(s.name, s.kind) for s in segs] == [("annotations", "coco")]
    s = read_survey(segs)
    assert s.frames["image"].tolist() == ["a.jpg"] and len(s.annotations) == 1
    assert sorted(p.kind for p in s.problems) == ["bad-labels", "missing-image"]
    assert any("gone.jpg" in str(p) for p in s.problems)


def test_coco_file_that_is_not_json_is_one_problem(tmp_path):
    (tmp_path / "annotations.json").write_text("{not json")
    s = read_survey([tmp_path])
    assert len(s.frames) == 0
    assert [p.kind for p in s.problems if p.kind != "empty-segment"] == ["bad-labels"]


def _yolo(tmp_path, names="names: [stop, yield]\n"):
    (tmp_path / "data.yaml").write_text(names)


def test_yolo_normalised_centre_and_size_become_pixel_edges(tmp_path):
    _yolo(tmp_path)
    _image(tmp_path / "images" / "train" / "a.jpg")
    _image(tmp_path / "images" / "train" / "b.jpg")
    labels = tmp_path / "labels" / "train"
    labels.mkdir(parents=True)
    # centre (0.25 W, 0.5 H) = (10, 15), size (0.25 W, 0.2 H) = (10, 6)
    (labels / "a.txt").write_text("1 0.25 0.5 0.25 0.2\n")
    (labels / "b.txt").write_text("")  # an image without signs: a valid negative
    s = read_survey([tmp_path])
    assert [seg.kind for seg in s.segments] == ["yolo"]
    assert np.allclose(_boxes(s.annotations), [[10 - 5, 15 - 3, 10 + 5, 15 + 3]])
    assert s.annotations["label"].tolist() == ["yield"]
    assert s.frames["image"].tolist() == ["images/train/a.jpg", "images/train/b.jpg"]
    assert s.problems == []


def test_yolo_class_beyond_names_and_a_missing_label_file(tmp_path):
    _yolo(tmp_path, "names:\n  0: stop\n")
    _image(tmp_path / "images" / "a.jpg")
    _image(tmp_path / "images" / "b.jpg")
    (tmp_path / "labels").mkdir()
    (tmp_path / "labels" / "a.txt").write_text("0 0.5 0.5 0.2 0.2\n3 0.5 0.5 0.2 0.2\n")
    s = read_survey([tmp_path])
    assert len(s.annotations) == 1 and len(s.frames) == 2
    assert sorted(p.kind for p in s.problems) == ["bad-labels", "no-labels"]
    bad = next(p for p in s.problems if p.kind == "bad-labels")
    assert "a.txt" in bad.path and "class id 3 is beyond the 1 names" in bad.message


def _voc_xml(name, objects, location=""):
    objs = "".join(
        f"<object><name>{n}</name><difficult>{d}</difficult><bndbox><xmin>{b[0]}</xmin>"
        f"<ymin>{b[1]}</ymin><xmax>{b[2]}</xmax><ymax>{b[3]}</ymax></bndbox></object>"
        for n, b, d in objects
    )
    return (
        f"<annotation><filename>{name}</filename><size><width>{W}</width><height>{H}</height>"
        f"</size>{location}{objs}</annotation>"
    )


def test_voc_one_based_inclusive_indices_become_edges(tmp_path):
    _image(tmp_path / "JPEGImages" / "a.jpg")
    (tmp_path / "Annotations").mkdir()
    xml = _voc_xml("a.jpg", [("stop", (6, 7, 15, 16), 0), ("yield", (20, 2, 30, 9), 1)])
    (tmp_path / "Annotations" / "a.xml").write_text(xml)
    s = read_survey([tmp_path])
    assert [seg.kind for seg in s.segments] == ["voc"]
    # pixels 6..15 (1-based, inclusive) are the 0-based edges 5 .. 15: 10 pixels wide
    assert _boxes(s.annotations) == [[5, 6, 15, 16], [19, 1, 30, 9]]
    assert s.annotations["ignore"].tolist() == [False, True]


def test_a_voc_layout_with_camera_positions_stays_an_arts_segment(tmp_path):
    _image(tmp_path / "JPEGImages" / "a.jpg")
    (tmp_path / "Annotations").mkdir()
    loc = "<Location><Latitude>44.0</Latitude><Longitude>-73.0</Longitude></Location>"
    (tmp_path / "Annotations" / "a.xml").write_text(_voc_xml("a.jpg", [], loc))
    assert [s.kind for s in find_segments([tmp_path])] == ["arts"]


@pytest.mark.parametrize("kind", ["gtsdb", "yolo"])
def test_inspect_reports_a_box_only_set_like_a_segment(tmp_path, kind):
    from typer.testing import CliRunner

    from signhunter.cli.app import build_app

    _image(tmp_path / "images" / "a.jpg")
    if kind == "gtsdb":
        (tmp_path / "gt.txt").write_text("a.ppm;1;1;4;4;1\n")
    else:
        _yolo(tmp_path)
        (tmp_path / "labels").mkdir()
        (tmp_path / "labels" / "a.txt").write_text("0 0.5 0.5 0.2 0.2\n")
    res = CliRunner().invoke(build_app(), ["inspect", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert f"1 ({kind} 1)" in res.output
    assert "no GPS (box-only)" in res.output
