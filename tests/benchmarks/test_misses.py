"""benchmarks.misses: a false negative counted by how often the detector found it."""

from __future__ import annotations

import pandas as pd
from arts_builders import write_arts_frame

from benchmarks.misses import bin_of, main, miss_counts, sightings


def test_sightings_count_the_matched_detections_of_each_sign_per_segment():
    seen = sightings(["a", None, "a", "b", "a"], ["s0", "s0", "s0", "s0", "s1"])
    assert seen == {("s0", "a"): 2, ("s0", "b"): 1, ("s1", "a"): 1}


def test_the_bins_are_never_once_two_or_three_and_more():
    assert [bin_of(n) for n in (0, 1, 2, 3, 4, 9)] == ["never", "once", "2-3", "2-3", "4+", "4+"]


def test_only_the_false_negatives_are_counted_each_in_its_segment():
    seen = sightings(["a", "a", "a", "a", "b", "c", "c"], ["s0"] * 4 + ["s0", "s0", "s1"])
    matches = pd.DataFrame(
        {
            "segment": ["s0", "s0", "s0", "s1", "s1", "s0"],
            "outcome": ["FN", "FN", "FN", "FN", "FN", "TP"],
            # a: 4 detections; b: 1; c: 1 in s0, 1 in s1 (two signs of one id, apart); d: none
            "truth_sign_id": ["a", "b", "d", "c", "e", "c"],
        }
    )
    assert miss_counts(matches, seen) == {"never": 2, "once": 2, "2-3": 0, "4+": 1}


def test_a_bad_world_or_table_is_named_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"not parquet")
    empty = tmp_path / "empty"
    empty.mkdir()
    world = tmp_path / "world"
    write_arts_frame(world / "seg_000", "000000")
    for survey, named in ((empty, empty), (world, bad)):
        assert main([str(bad), str(survey), str(tmp_path / "m.parquet")]) == 1
        err = capsys.readouterr().err
        assert err.startswith(f"error: {named}: ") and err.count("\n") == 1
