from __future__ import annotations

import pandas as pd

from benchmarks.validation_worlds import read_worlds, repoint, stored_detections
from signhunter.tables import read_table, write_table


def _detections(n: int = 2) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "detection_id": range(n),
            "segment": ["seg_000"] * n,
            "image": [f"JPEGImages/{i}.jpg" for i in range(n)],
            "frame": range(n),
            "camera_lat": [44.0] * n,
            "camera_lon": [-73.0] * n,
            "camera_heading": [90.0] * n,
            "x1": [10.0] * n,
            "y1": [20.0] * n,
            "x2": [30.0] * n,
            "y2": [40.0] * n,
            "label": ["R1-1"] * n,
            "score": [0.9] * n,
            "forward_m": [12.0] * n,
            "left_m": [-3.0] * n,
            "lat": [44.0001] * n,
            "lon": [-73.0] * n,
        }
    )


def test_the_shipped_worlds_file_names_six_worlds_of_distinct_seeds():
    worlds = read_worlds()
    assert list(worlds) == ["val", "val2", "val3", "val4", "val5", "val6"]
    assert [w["seed"] for w in worlds.values()] == [3000, 3100, 3200, 3300, 3400, 3500]


def test_stored_detections_are_used_only_when_the_shipped_detector_made_them(tmp_path):
    store = tmp_path / "store"
    store.mkdir()
    assert stored_detections("w", store, "abc") == (None, "none stored")
    meta = {"model_sha256": "abc" * 8, "segments": {"seg_000": "/elsewhere/w/seg_000"}}
    write_table(_detections(), store / "w-dets.parquet", "detections", meta)
    path, why = stored_detections("w", store, "abc" * 8)
    assert (path, why) == (store / "w-dets.parquet", "stored")
    path, why = stored_detections("w", store, "def" * 8)
    assert path is None
    assert (
        why == f"{store / 'w-dets.parquet'} was made by detector abcabcabcabc, not the shipped one"
    )


def test_a_copied_table_points_at_the_world_made_here(tmp_path):
    meta = {"model_sha256": "abc", "segments": {"seg_000": "/elsewhere/w/seg_000"}}
    write_table(_detections(), tmp_path / "stored.parquet", "detections", meta)
    repoint(tmp_path / "stored.parquet", tmp_path / "copy.parquet", tmp_path / "data" / "w")
    copy = read_table(tmp_path / "copy.parquet", "detections")
    assert copy.attrs["signhunter"]["segments"] == {
        "seg_000": str((tmp_path / "data" / "w" / "seg_000").resolve())
    }
    assert copy.attrs["signhunter"]["model_sha256"] == "abc"
    assert len(copy) == 2
