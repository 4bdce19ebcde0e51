"""Peak memory of ``signhunter detect`` against the number of frames: bounded, not growing.

    .venv/bin/python -m benchmarks.detect_memory [--frames 15 60] [--width 960 --height 540]

Makes one synthetic segment per frame count (same seed, so the shorter is the start of the
longer), runs ``signhunter detect`` on each in a fresh process with the shipped model and reads
the child's peak RSS (``getrusage``). Frames are decoded per batch and the table is kept in
parts, so the peak should not grow with the frames: the ratio of the long run's peak to the
short run's is the figure (docs/benchmarks.md quotes it).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path


def peak_rss_mb(argv: list[str]) -> float:
    """Peak resident memory (MB) of one child process running the signhunter CLI."""
    code = (
        "import resource, subprocess, sys;"
        "r = subprocess.run(sys.argv[1:]);"
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr);"
        "sys.exit(r.returncode)"
    )
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(
        [sys.executable, "-c", code, sys.executable, "-m", "signhunter", *argv],
        capture_output=True,
        text=True,
        env=env,
    )
    if r.returncode != 0:
        raise SystemExit(r.stderr[-2000:])
    return int(r.stderr.strip().splitlines()[-1]) / 1024  # ru_maxrss is in kB on Linux


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, nargs="+", default=[15, 60])
    ap.add_argument("--width", type=int, default=960)
    ap.add_argument("--height", type=int, default=540)
    ap.add_argument("--runtime", default="auto")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.frames:
            world = Path(tmp) / f"w{n}"
            subprocess.run(
                [sys.executable, "-m", "signhunter", "synth", str(world), "--segments", "1",
                 "--frames", str(n), "--seed", "5", "--environment", "town",
                 "--size", f"{args.width}x{args.height}"],
                check=True, capture_output=True,
            )  # fmt: skip
            out = Path(tmp) / f"d{n}.parquet"
            mb = peak_rss_mb(
                [
                    "detect",
                    str(world),
                    "-o",
                    str(out),
                    "--workers",
                    "0",
                    "--threads",
                    "1",
                    "--runtime",
                    args.runtime,
                ]  # fmt: skip
            )
            rows.append((n, mb))
    base = rows[0][1]
    print(
        f"| frames ({args.width}x{args.height}), --runtime {args.runtime} | peak RSS of detect "
        f"| against {rows[0][0]} |"
    )
    print("|---|---|---|")
    for n, mb in rows:
        print(f"| {n} | {mb:.0f} MB | {mb / base:.2f}x |")


if __name__ == "__main__":
    main()
