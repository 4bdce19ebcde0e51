"""benchmarks/bench_track.py: the toy world it falls back on, and the parallax gate's cost."""

from __future__ import annotations

import sys
from pathlib import Path

from track_helpers import two_signs

from benchmarks import bench_track


def test_the_benchmark_finds_the_toy_world_of_the_tests():
    scene = Path(bench_track.ROOT / "tests" / "helpers" / "track_scene.py")
    assert scene.is_file() and str(scene.parent) in sys.path


def test_the_gates_cost_is_the_ratio_of_the_two_medians():
    out = bench_track.gate_cost(two_signs(frames=range(6)), repeats=3)
    assert out["detections"] == 12
    assert out["seconds_on"] > 0 and out["seconds_off"] > 0
    assert abs(out["ratio"] - out["seconds_on"] / out["seconds_off"]) < 1e-2 * out["ratio"]
