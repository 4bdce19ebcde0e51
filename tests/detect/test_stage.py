from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import detect_world as world_mod
import numpy as np
import pandas as pd
import pytest

from signhunter import tables
from signhunter.detect.config import DetectConfig
from signhunter.detect.stage import detect

ALL = DetectConfig(score_threshold=0.0, num_workers=0, chunk_frames=3)  # random weights: keep all


def test_detect_writes_a_valid_detections_table(world, tiny_model, tmp_path):
    from signhunter.geo import offset_to_position

    _, survey = world
    res = detect(
        survey.frames, survey.roots, tiny_model, DetectConfig(score_threshold=0.0, num_workers=1)
    )
    df = res.table
    assert res.summary.frames == len(survey.frames) and not res.summary.skipped and len(df) > 0
    tables.write_table(df, tmp_path / "d.parquet", "detections")
    back = tables.read_table(tmp_path / "d.parquet", "detections")
    assert list(back.columns[: len(tables.DETECTIONS.names)]) == tables.DETECTIONS.names
    assert back["detection_id"].is_unique
    assert set(back["label"]) <= set(tiny_model.config.classes)
    # ids run in frame order
    order = back.sort_values("detection_id")
    assert order[["segment", "frame"]].apply(tuple, axis=1).is_monotonic_increasing
    lat, lon = offset_to_position(
        back["camera_lat"],
        back["camera_lon"],
        back["camera_heading"],
        back["forward_m"],
        back["left_m"],
    )
    assert np.allclose(back["lat"], lat) and np.allclose(back["lon"], lon)
    geo = detect(
        survey.frames,
        survey.roots,
        tiny_model,
        DetectConfig(score_threshold=0.0, num_workers=0, transform="geodesic"),
    )
    gap = np.hypot(geo.table["lat"] - df["lat"], geo.table["lon"] - df["lon"])
    assert gap.max() < 1e-6  # the two transforms agree to centimetres at these distances


class Interrupted(Exception):
    pass


@pytest.mark.slow
def test_an_interrupted_run_resumes_to_the_same_table(world, tiny_model, tmp_path):
    _, survey = world
    whole = detect(survey.frames, survey.roots, tiny_model, ALL).table

    def stop_after_two(done, total, info=""):
        if done >= 6:
            raise Interrupted

    work = tmp_path / ".d.parquet.parts"
    with pytest.raises(Interrupted):
        detect(
            survey.frames,
            survey.roots,
            tiny_model,
            ALL,
            work_dir=work,
            model_id="m",
            progress=stop_after_two,
        )
    assert len(list(work.glob("part-*.json"))) == 2
    res = detect(survey.frames, survey.roots, tiny_model, ALL, work_dir=work, model_id="m")
    assert res.summary.reused_chunks == 2
    pd.testing.assert_frame_equal(res.table, whole)
    # another model's parts are not reused
    other = detect(survey.frames, survey.roots, tiny_model, ALL, work_dir=work, model_id="n")
    assert other.summary.reused_chunks == 0


def test_a_corrupt_image_mid_run_is_skipped_and_named(tiny_model, tmp_path):
    from signhunter.io.segments import read_survey

    world_mod.write_world(tmp_path, n_segments=1, n_frames=4)
    survey = read_survey([tmp_path])
    bad = tmp_path / "seg0" / "JPEGImages" / "000002.jpg"
    bad.write_bytes(b"\xff\xd8 not a jpeg any more")  # after the survey was read
    res = detect(survey.frames, survey.roots, tiny_model, ALL)
    assert [Path(p).name for p, _ in res.summary.skipped] == ["000002.jpg"]
    assert set(res.table["image"]) == {
        "JPEGImages/000000.jpg",
        "JPEGImages/000001.jpg",
        "JPEGImages/000003.jpg",
    }


def test_no_frames_gives_an_empty_table(tiny_model):
    empty = tables.empty_frame("frames")
    res = detect(empty, {}, tiny_model, ALL)
    assert res.summary.frames == 0 and list(res.table.columns) == tables.DETECTIONS.names


def test_sign_here_score_is_what_the_threshold_cuts():
    import pandas as pd

    from signhunter.detect.stage import sign_here_score

    two = pd.DataFrame({"score": [0.1], "det_score": [0.8], "sign_score": [0.5]})
    one = pd.DataFrame({"score": [0.3]})
    assert sign_here_score(two).tolist() == [0.8 * 0.5]
    assert sign_here_score(one).tolist() == [0.3]


def test_a_repaired_image_is_detected_again_on_resume(tiny_model, tmp_path):
    """Interrupted with a truncated frame (skipped in its part), the frame repaired, resumed:
    the repaired frame's part is made again (it was reused, its detections missing), the
    others reused; the table equals an uninterrupted run on the repaired images."""
    from signhunter.io.segments import read_survey

    world_mod.write_world(tmp_path / "w", n_segments=1, n_frames=4)
    survey = read_survey([tmp_path / "w"])
    image = tmp_path / "w" / "seg0" / "JPEGImages" / "000001.jpg"
    good = image.read_bytes()
    image.write_bytes(good[: len(good) // 2])  # truncated: skipped by detect
    one = replace(ALL, chunk_frames=1)
    work = tmp_path / ".d.parquet.parts"
    first = detect(survey.frames, survey.roots, tiny_model, one, work_dir=work, model_id="m")
    assert [Path(p).name for p, _ in first.summary.skipped] == ["000001.jpg"]
    image.write_bytes(good)  # repaired
    again = detect(survey.frames, survey.roots, tiny_model, one, work_dir=work, model_id="m")
    fresh = detect(survey.frames, survey.roots, tiny_model, one)
    assert again.summary.reused_chunks == 3 and not again.summary.skipped
    pd.testing.assert_frame_equal(again.table, fresh.table)


def test_the_frames_time_is_carried_into_the_detections_where_the_input_has_one():
    """Frames with a ``time`` (a frames table, a video's frames): each detection gets its
    frame's; frames without one give a table without the column (ARTS tables unchanged)."""
    import torch

    from signhunter.detect.stage import _rows, finish

    frames = pd.DataFrame(
        {
            "segment": ["s", "s"],
            "image": ["a.jpg", "b.jpg"],
            "frame": [0, 1],
            "camera_lat": [44.0, 44.0001],
            "camera_lon": [-73.0, -73.0],
            "camera_heading": [0.0, 0.0],
            "width": [64, 64],
            "height": [48, 48],
            "time": [100.0, 101.0],
        }
    )
    out = {
        "boxes": torch.tensor([[1.0, 2.0, 11.0, 12.0], [20.0, 2.0, 30.0, 12.0]]),
        "scores": torch.tensor([0.9, 0.8]),
        "labels": torch.tensor([0, 0]),
        "offsets": torch.tensor([[10.0, 1.0], [12.0, -1.0]]),
    }
    timed = finish(_rows(frames, [out, out], ("sign",), 0.5), "spherical")
    assert list(timed["time"]) == [100.0, 100.0, 101.0, 101.0]
    plain = finish(_rows(frames.drop(columns="time"), [out, out], ("sign",), 0.5), "spherical")
    assert "time" not in plain.columns and len(plain) == 4
