"""The paper's tables on synthetic segments made with seeds nobody trained on.

    .venv/bin/python -m benchmarks.end_to_end --world data/test [--segments 6 --frames 60
        --seed 2000] [--model DIR] [--threads 2]

Makes the world (unless it exists), detects once with the shipped (or given) detector, then:
- end to end (the default run: learned tracker, weighted condensing): TP, FN, FP, F1, error;
- the sign filters (none: the paper's one sign per track; count; the learned confidence);
- the four condensing methods on the learned tracker's tracks (the paper's comparison table);
- the three trackers (learned, geometric, IoU): IDF1/MOTA/HOTA against the annotations and the
  end-to-end counts, on the detector's detections and on oracle detections (truth boxes with the
  default detector noise).
Prints Markdown tables (docs/results.md quotes them) and writes JSON with --json.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from signhunter.condense.config import SIGN_FILTERS, CondenseConfig
from signhunter.condense.stage import condense
from signhunter.detect.config import DetectConfig
from signhunter.detect.evaluation import evaluate_detections
from signhunter.detect.stage import detect, sign_here_score
from signhunter.detect.weights import load_model
from signhunter.evaluate.config import EvaluateConfig
from signhunter.evaluate.stage import evaluate
from signhunter.io.segments import read_survey
from signhunter.synth.config import SynthConfig
from signhunter.synth.generate import generate
from signhunter.tables import read_table, write_table
from signhunter.track.config import TrackConfig
from signhunter.track.images import image_loader, with_image_sizes
from signhunter.track.mot import tracking_metrics
from signhunter.track.noise import apply_noise, default_noise
from signhunter.track.stage import track

KEYS = (
    "tp",
    "fn",
    "fp",
    "precision",
    "recall",
    "f1",
    "error_mean_m",
    "error_std_m",
    "error_median_m",
)


def _row(name: str, m: dict) -> str:
    def f(v, d=3):
        return "-" if v is None else f"{v:.{d}f}"

    return (
        f"| {name} | {m['tp']} | {m['fn']} | {m['fp']} | {f(m['precision'])} | "
        f"{f(m['recall'])} | {f(m['f1'])} | {f(m['error_mean_m'], 2)} | "
        f"{f(m['error_std_m'], 2)} | {f(m['error_median_m'], 2)} |"
    )


HEADER = (
    "| {} | TP | FN | FP | precision | recall | F1 | mean error (m) | std (m) | "
    "median (m) |\n|---|---|---|---|---|---|---|---|---|---|"
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", type=Path, default=Path("data/test"))
    ap.add_argument("--segments", type=int, default=6)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--seed", type=int, default=2000)
    ap.add_argument("--model", type=Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--radius", type=float, default=15.0)
    ap.add_argument("--json", type=Path)
    ap.add_argument(
        "--save-detections", type=Path, help="Write the low-threshold detections table here."
    )
    ap.add_argument(
        "--detections",
        type=Path,
        help="Reuse a table written by --save-detections (same world and model) instead of "
        "detecting again.",
    )
    args = ap.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    if not args.world.exists():
        generate(
            SynthConfig(segments=args.segments, frames=args.frames, seed=args.seed), args.world
        )
    survey = read_survey([args.world])
    truth_segments = [s.name for s in survey.segments]
    ann = survey.annotations
    roots = {k: str(Path(v).resolve()) for k, v in survey.roots.items()}
    model, info = load_model(args.model)
    # one detection pass at a low threshold serves both the mAP (whose precision-recall curve
    # needs the low scores) and the pipeline (cut at detect's default threshold, as detect does:
    # on "a sign is here", det_score x sign_score for a two-stage model)
    t0 = time.perf_counter()
    if args.detections is not None:
        all_dets = read_table(args.detections, "detections")
    else:
        low = DetectConfig(num_workers=0, score_threshold=0.05)
        all_dets = detect(survey.frames, survey.roots, model, low).table
        if args.save_detections is not None:
            write_table(all_dets, args.save_detections, "detections")
    t_detect = time.perf_counter() - t0
    own = sign_here_score(all_dets)
    dets = all_dets[own >= DetectConfig().score_threshold].reset_index(drop=True)
    detector = evaluate_detections(all_dets, ann, survey.frames)
    dets.attrs["signhunter"] = {"segments": roots}
    load, _ = image_loader(roots, None)
    ev = EvaluateConfig(radius_m=args.radius)
    out: dict = {
        "world": str(args.world),
        "frames": len(survey.frames),
        "annotations": len(ann),
        "truth_signs": int(ann.groupby("segment")["sign_id"].nunique().sum()),
        "detections": len(dets),
        "detect_seconds": t_detect,
        "model": info.path,
        "detector": {k: detector[k] for k in ("map50", "gps_error", "n_true_detections")},
    }

    def run_tracker(d, method):
        cfg = replace(TrackConfig(), method=method)
        d = with_image_sizes(d, roots, None) if "width" not in d.columns else d
        t = time.perf_counter()
        tracks = track(d, cfg, load).table
        return tracks, time.perf_counter() - t

    def scores(tracks, method="weighted", sign_filter=CondenseConfig().sign_filter):
        signs = condense(tracks, CondenseConfig(method=method, sign_filter=sign_filter)).table
        return evaluate(signs, ann, ev, truth_segments).summary

    # end to end and the condensing methods, on the learned tracker's tracks
    tracks, _ = run_tracker(dets, "learned")
    out["condense"] = {m: scores(tracks, m) for m in ("foi", "weighted", "triangulation", "mrf")}
    # which condensed signs are kept: every one (the paper), by count, by learned confidence
    out["sign_filters"] = {f: scores(tracks, sign_filter=f) for f in SIGN_FILTERS}
    # the trackers, on the detector's detections and on oracle detections
    oracle = apply_noise(ann, default_noise(), np.random.default_rng(0))
    out["trackers"] = {}
    for source, d in (("detector", dets), ("oracle", oracle)):
        for method in ("learned", "geometric", "iou"):
            tr, secs = run_tracker(d, method)
            mot = tracking_metrics(tr, ann)
            out["trackers"][f"{source}/{method}"] = {
                "e2e": scores(tr),
                "mot": mot,
                "detections_per_s": len(d) / max(secs, 1e-9),
            }

    print(
        f"world {args.world}: {out['frames']} frames, {out['truth_signs']} truth signs, "
        f"{out['detections']} detections ({t_detect / max(out['frames'], 1):.2f} s/frame)\n"
    )
    g = detector["gps_error"]
    print(
        f"detector: mAP@0.5 {detector['map50']:.3f}; GPS error of true detections: median "
        f"{g['median_m']} m, mean {g['mean_m']} m over {g['n']}\n"
    )
    print(HEADER.format("condensing (learned tracker)"))
    for m, r in out["condense"].items():
        print(_row(m, r))
    print()
    print(HEADER.format("sign filter (learned, weighted)"))
    for f, r in out["sign_filters"].items():
        print(_row(f, r))
    print()
    print(HEADER.format("tracker (weighted condensing)"))
    for k, r in out["trackers"].items():
        print(_row(k, r["e2e"]))
    print("\n| tracker | IDF1 | MOTA | HOTA | detections/s |\n|---|---|---|---|---|")
    for k, r in out["trackers"].items():
        m = r["mot"]
        print(
            f"| {k} | {m['idf1']:.3f} | {m['mota']:.3f} | {m['hota']:.3f} | "
            f"{r['detections_per_s']:.0f} |"
        )
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    main()
