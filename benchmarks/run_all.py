"""Every benchmark behind docs/benchmarks.md, one after the other (``make bench``).

Each prints its own table; the figures in docs/ were made with exactly these commands. Speed is
always reported as a ratio against a baseline measured in the same run.
"""

from __future__ import annotations

import subprocess
import sys

COMMANDS = [
    [sys.executable, "-m", "benchmarks.geodesy_disagreement"],
    [sys.executable, "-m", "benchmarks.bench_synth", "--segments", "3", "--frames", "20"],
    [
        sys.executable,
        "benchmarks/bench_detect.py",
        "--threads",
        "2",
        "--frames",
        "2",
        "--configs",
        "default",
        "paper",
    ],
    [sys.executable, "-m", "benchmarks.bench_classifier", "--threads", "1"],
    [sys.executable, "benchmarks/bench_track.py"],
    [sys.executable, "-m", "benchmarks.detect_memory", "--frames", "40", "200"],
    [sys.executable, "-m", "benchmarks.ray_engine", "--segments", "8", "--frames", "80"],
    [
        sys.executable,
        "-m",
        "benchmarks.detect_profile",
        "--threads",
        "1",
        "--runtimes",
        "openvino",
        "onnx",
    ],
    [
        sys.executable,
        "-m",
        "benchmarks.detect_runtime",
        "--threads",
        "1",
        "--runtimes",
        "torch",
        "onnx",
        "openvino",
        "onnx-int8",
    ],
    [sys.executable, "-m", "benchmarks.detect_int8", "--threads", "1"],
    [
        sys.executable,
        "-m",
        "benchmarks.detect_vs_paper",
        "--threads",
        "1",
        "--runtimes",
        "auto",
        "torch",
        "onnx-int8",
    ],
    [sys.executable, "-m", "benchmarks.detect_overlap", "--threads", "2"],
    [sys.executable, "-m", "benchmarks.end_to_end", "--world", "data/test"],
]


def main() -> int:
    failed = 0
    for cmd in COMMANDS:
        print(f"\n$ {' '.join(cmd[1:])}", flush=True)
        failed += subprocess.call(cmd) != 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
