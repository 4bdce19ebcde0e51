"""The ray engine against the local engine on the same frames, in one run: identical tables,
throughput per worker, peak memory per actor; and the stages after detect beside it.

    .venv/bin/python -m benchmarks.ray_engine [--segments 4 --frames 10 --size 960x540]

Makes a synthetic town world (seed 5), then detects it with the shipped model (the default
runtime) three times: the local engine on one thread (one core), the local engine on
``--cpus`` threads (the whole machine), and the ray engine on a private local Ray cluster of
``--cpus`` CPUs (default 2) with that many 1-thread actors. Two figures (bar: >= 0.9x): the ray
engine's throughput against the local engine's on the same CPUs, and the stricter one *per
actor* against the one-thread local engine, with the actors' start (process, torch import,
model load, compile) and Ray's scheduling counted, and inside the actors (each segment's time
in its actor, decoding included: the steady state of a long survey); the one-thread tables are
compared row for row (they must be equal: same thread count, same batches). Each actor's peak
RSS is read from ``/proc/PID/status`` (VmHWM) while it runs. Then track (learned), condense
and evaluate run on the local detections, and their time is given as a share of detect's (bar:
< 2 %).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def actor_peaks_mb() -> dict[int, float]:
    """VmHWM (peak RSS, MB) of each Ray Data actor process alive now."""
    out = {}
    for d in Path("/proc").iterdir():
        try:
            if not (d.name.isdigit() and b"MapWorker" in (d / "cmdline").read_bytes()):
                continue
            for line in (d / "status").read_text().splitlines():
                if line.startswith("VmHWM:"):
                    out[int(d.name)] = int(line.split()[1]) / 1024
        except OSError:
            continue
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--segments", type=int, default=4)
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--size", default="960x540")
    ap.add_argument("--cpus", type=int, default=2)
    args = ap.parse_args()

    from dataclasses import replace

    import pandas as pd
    import ray
    import torch

    from signhunter.detect.config import DetectConfig
    from signhunter.engines import EngineConfig, make_engine
    from signhunter.io.segments import read_survey

    config = DetectConfig(num_workers=0, threads=1)
    with tempfile.TemporaryDirectory() as tmp:
        world = Path(tmp) / "w"
        subprocess.run(
            [sys.executable, "-m", "signhunter", "synth", str(world), "--segments",
             str(args.segments), "--frames", str(args.frames), "--seed", "5",
             "--environment", "town", "--size", args.size],
            check=True, capture_output=True,
        )  # fmt: skip
        survey = read_survey([world])
        n = len(survey.frames)

        torch.set_num_threads(args.cpus)
        t0 = time.perf_counter()
        whole = make_engine().detect_survey(survey, None, replace(config, threads=args.cpus))
        whole_s = time.perf_counter() - t0
        torch.set_num_threads(1)
        t0 = time.perf_counter()
        local = make_engine().detect_survey(survey, None, config)
        local_s = time.perf_counter() - t0

        ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
        try:
            peaks = {}

            def seen(done, total, info=""):
                for pid, mb in actor_peaks_mb().items():
                    peaks[pid] = max(mb, peaks.get(pid, 0.0))

            engine = make_engine(EngineConfig("ray", actors=args.cpus, actor_threads=1))
            t0 = time.perf_counter()
            remote = engine.detect_survey(survey, None, config, progress=seen)
            ray_s = time.perf_counter() - t0
        finally:
            ray.shutdown()
        same = local.table.equals(remote.table)
        pd.testing.assert_frame_equal(local.table, remote.table)

        t_local = n / local_s
        per_actor = n / ray_s / args.cpus
        steady = n / sum(engine.actor_seconds.values())  # inside the actors: no start
        t_whole = n / whole_s
        print(
            f"{n} frames at {args.size}, {args.segments} segments; shipped model, runtime "
            f"{local.summary.runtime}"
        )
        print("| engine | seconds | frames/s | per worker | vs local, same CPUs | per worker |")
        print("|---|---|---|---|---|---|")
        print(f"| local, {args.cpus} threads | {whole_s:.1f} | {t_whole:.3f} | - | 1.00x | - |")
        print(f"| local, 1 thread | {local_s:.1f} | {t_local:.3f} | {t_local:.3f} | - | 1.00x |")
        print(
            f"| ray, {args.cpus} actors x 1 thread | {ray_s:.1f} | {n / ray_s:.3f} | "
            f"{per_actor:.3f} | {n / ray_s / t_whole:.2f}x | {per_actor / t_local:.2f}x |"
        )
        print(f"| ray, in the actors | - | - | {steady:.3f} | - | {steady / t_local:.2f}x |")
        print(f"local on {args.cpus} threads: {len(whole.table)} detections")
        print(f"identical tables: {'yes' if same else 'NO'} ({len(local.table)} detections)")
        if peaks:
            print(
                "peak RSS per actor: "
                + ", ".join(f"{mb:.0f} MB" for mb in sorted(peaks.values()))
                + f" (frames per segment: {args.frames})"
            )
        stages_share(survey, local, local_s)


def stages_share(survey, detected, detect_s: float) -> None:
    """Track (learned), condense and evaluate on the local detections: their time against
    detect's."""
    from signhunter.condense.stage import condense
    from signhunter.evaluate.config import EvaluateConfig
    from signhunter.evaluate.stage import evaluate
    from signhunter.track.stage import track

    t0 = time.perf_counter()
    tracked = track(detected.table, upstream=detected.metadata)
    t1 = time.perf_counter()
    signs = condense(tracked.table, upstream=tracked.metadata)
    t2 = time.perf_counter()
    evaluate(signs.table, survey.annotations, EvaluateConfig(), [s.name for s in survey.segments])
    t3 = time.perf_counter()
    rest = t3 - t0
    print(
        f"track {t1 - t0:.2f} s, condense {t2 - t1:.2f} s, evaluate {t3 - t2:.2f} s: "
        f"{rest:.2f} s = {100 * rest / detect_s:.2f} % of detect's {detect_s:.1f} s"
    )


if __name__ == "__main__":
    main()
