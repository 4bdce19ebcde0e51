"""Tracker benchmark: train (or load) the similarity network, then IDF1 / MOTA / HOTA of the
learned tracker and both baselines on unseen seeds, with oracle detections (truth boxes with the
default detector noise), and the tracking speed in detections per second.

    .venv/bin/python benchmarks/bench_track.py                      # the toy world of the tests
    .venv/bin/python benchmarks/bench_track.py --train DIR --test DIR --model M --save
    .venv/bin/python benchmarks/bench_track.py --test DIR --model M [--detections D.parquet]

Without ``--train``/``--test`` it uses the seeded toy scene of ``tests/helpers/track_scene.py``
(flat grey frames, one coloured square per sign). Prints a JSON document; docs/tracker.md
quotes it. ``parallax_gate_cost`` is the time the geometric tracker (the cheapest cost, so the
gate's share is the largest) takes with the parallax gate over the time without it, runs of
the two interleaved in this process (median of ``--repeats`` each).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "helpers"))  # track_scene, the toy world


def survey_data(path):
    from signhunter.io.images import read_image
    from signhunter.io.segments import read_survey

    s = read_survey([path])
    return s.annotations, (lambda seg, im: read_image(Path(s.roots[seg]) / im))


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--train", type=Path)
    p.add_argument("--test", type=Path)
    p.add_argument(
        "--detections",
        type=Path,
        help="a detections table of --test (e.g. the shipped detector's) instead of oracle",
    )
    p.add_argument("--model", type=Path, help="use (or, with --save, write) this model")
    p.add_argument("--save", action="store_true", help="train and save to --model")
    p.add_argument("--segments", type=int, default=12)
    p.add_argument("--frames", type=int, default=20)
    p.add_argument("--signs", type=int, default=12)
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeats", type=int, default=5, help="runs each for the gate's cost")
    a = p.parse_args(argv)

    import torch
    from track_scene import loader, make_world

    from signhunter.track.config import SimilarityTrainConfig, TrackConfig
    from signhunter.track.mot import tracking_metrics
    from signhunter.track.noise import apply_noise, default_noise
    from signhunter.track.stage import track
    from signhunter.track.trackers import LearnedTracker
    from signhunter.track.train import train_similarity
    from signhunter.track.weights import load_similarity, save_similarity

    torch.set_num_threads(a.threads)
    noise = default_noise()
    report = {"noise": "default", "world": "synth" if a.train else "toy"}
    if a.model is not None and not a.save:
        net, header = load_similarity(a.model)
        report["percentiles"] = header.provenance.get("percentiles")
    else:
        if a.train:
            ann, load = survey_data(a.train)
        else:
            ann, images = make_world(a.segments, a.frames, a.signs, seed=a.seed)
            load = loader(images)
        cfg = SimilarityTrainConfig(epochs=a.epochs, seed=a.seed, num_threads=a.threads)
        t = time.perf_counter()
        res = train_similarity(ann, load, noise, cfg)
        report["train_seconds"] = round(time.perf_counter() - t, 1)
        report["percentiles"] = {str(k): round(v, 4) for k, v in res.percentiles.items()}
        report["test_pairs"] = res.test_metrics
        report["counts"] = res.counts
        report["history"] = res.history
        net = res.net
        if a.save and a.model is not None:
            save_similarity(
                a.model,
                net,
                provenance={
                    "command": "python benchmarks/bench_track.py " + " ".join(sys.argv[1:]),
                    "percentiles": report["percentiles"],
                    "counts": res.counts,
                    "test": res.test_metrics,
                    "history": res.history,
                    "noise": noise.summary(),
                },
            )
    # unseen seeds
    if a.test:
        tann, tload = survey_data(a.test)
    else:
        tann, timages = make_world(max(a.segments // 2, 3), a.frames, a.signs, seed=a.seed + 9999)
        tload = loader(timages)
    if a.detections is not None:
        from signhunter.tables import read_table

        dets = read_table(a.detections, "detections")
        report["detections"] = str(a.detections)
    else:
        dets = apply_noise(tann, noise, np.random.default_rng(a.seed + 1))
        dets = dets.drop(columns=["sign_id", "side", "assembly", "width", "height"])
        report["detections"] = "oracle (annotations + default noise)"
    report["test_set"] = {
        "segments": int(tann["segment"].nunique()),
        "annotations": int(len(tann)),
        "signs": int(tann["sign_id"].nunique()),
    }
    report["methods"] = {}
    for method in ("learned", "geometric", "iou"):
        for gap in (0, 2):
            cfg = TrackConfig(method=method, max_gap=gap)
            tracker = LearnedTracker(cfg, net=net) if method == "learned" else None
            result = track(dets, cfg, tload, tracker=tracker)
            out, summary = result.table, result.summary
            m = tracking_metrics(out, tann)
            report["methods"][f"{method} max_gap={gap}"] = {
                k: (round(m[k], 4) if isinstance(m[k], float) else m[k])
                for k in ("idf1", "mota", "hota", "assa", "num_switches", "tracks", "truth_signs")
            } | {"detections_per_second": round(summary.detections_per_second, 1)}
    report["parallax_gate_cost"] = gate_cost(dets, a.repeats)
    print(json.dumps(report, indent=2))


def gate_cost(dets, repeats: int) -> dict:
    """Median seconds of the geometric tracker with and without the parallax gate, the runs
    interleaved, and their ratio."""
    from signhunter.track.config import TrackConfig
    from signhunter.track.stage import track

    seconds: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(max(repeats, 1)):
        for gate in (False, True):
            start = time.perf_counter()
            track(dets, TrackConfig(method="geometric", parallax_gate=gate))
            seconds[gate].append(time.perf_counter() - start)
    on, off = float(np.median(seconds[True])), float(np.median(seconds[False]))
    return {
        "detections": int(len(dets)),
        "seconds_off": round(off, 6),
        "seconds_on": round(on, 6),
        "ratio": round(on / off, 3),
    }


if __name__ == "__main__":
    main()
