"""The detect stage with each batch's dense part beside the previous batch's rest, against the
same stage run batch after batch, in one run.

    .venv/bin/python -m benchmarks.detect_overlap [--threads 2] [--frames 12] [--repeats 2]
        [--runtime auto] [--workers 2]

Synthetic town frames at 1920x1080 (seed 11), the shipped model, the whole ``detect`` stage
(decoding in ``--workers`` DataLoader processes, the dense part, anchors and NMS, the crop
classifier, the offsets, the rows). The two entries take turns, each run best of ``--repeats``;
the serial one swaps :func:`signhunter.detect.overlap.overlapped` for its reference
:func:`~signhunter.detect.overlap.serial`. The tables must be equal.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from unittest import mock

from benchmarks.detect_profile import best_of


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--runtime", default="auto")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()

    import torch

    from signhunter.detect import overlap
    from signhunter.detect.config import DetectConfig
    from signhunter.detect.runtime import load_runtime, resolve_runtime
    from signhunter.detect.stage import detect
    from signhunter.detect.weights import load_model
    from signhunter.io.segments import read_survey
    from signhunter.synth.config import SynthConfig
    from signhunter.synth.generate import generate

    torch.set_num_threads(a.threads)
    name = resolve_runtime(a.runtime)
    config = DetectConfig(num_workers=a.workers, threads=a.threads, runtime=name)
    model, info = load_model()
    with tempfile.TemporaryDirectory() as tmp:
        generate(SynthConfig(segments=1, frames=a.frames, seed=11, environment="town"), tmp)
        survey = read_survey([Path(tmp)])
        frames = survey.frames.reset_index(drop=True)
        dense = load_runtime(name, model, info.path, a.threads, cache_dir=Path(tmp) / "cache")

        def run():
            return detect(frames, survey.roots, model, config, dense=dense)

        def run_serial():
            with mock.patch.object(overlap, "overlapped", overlap.serial):
                return run()

        run()  # warm-up: the first call, OpenVINO's compile for the shape
        times = {"serial": float("inf"), "overlapped": float("inf")}
        tables = {}
        for _ in range(a.repeats):
            for key, fn in (("serial", run_serial), ("overlapped", run)):
                sec, out = best_of(fn, 1)
                times[key] = min(times[key], sec)
                tables[key] = out.table
    same = tables["serial"].equals(tables["overlapped"])
    n = a.frames
    print(
        f"| detect, {n} frames 1920x1080, --runtime {name}, {a.threads} threads, "
        f"{a.workers} decoding workers | s/frame | against serial |"
    )
    print("|---|---|---|")
    for key in ("serial", "overlapped"):
        print(f"| {key} | {times[key] / n:.3f} | {times['serial'] / times[key]:.3f}x |")
    print(f"identical tables: {'yes' if same else 'NO'} ({len(tables['serial'])} detections)")


if __name__ == "__main__":
    main()
