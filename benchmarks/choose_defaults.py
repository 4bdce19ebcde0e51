"""Choose the detection cut and the condensing filters on held-out segments, and say where the
false positives come from.

    .venv/bin/python -m benchmarks.choose_defaults SEGMENT... --detections LOW.parquet
        [--cuts 0.4 0.5] [--trackers geometric learned] [--stitch 0 8]
        [--filters none count confidence] [--min-confidence model 0.3 0.5] [--radius 15]

``LOW.parquet`` is ``signhunter detect SEGMENT... --score-threshold 0.05`` with the model
under study. For each detection cut and tracker the segments are tracked once; every
condensing setting of the grid is then scored end to end (weighted condensing, class-agnostic,
``--radius``), with each sign filter (``none``: the paper's one sign per track; ``count``; the
learned ``confidence``). The false positives of each setting are split by what lies near them:
``duplicate`` (a truth sign within the radius that another prediction already took),
``misplaced`` (an unmatched truth sign within twice the radius) and ``phantom`` (nothing).
Use segments no model was trained on (the detector's held-out segments, or a world of its own
seed): these tables choose the defaults, and the test world must not.
"""

from __future__ import annotations

import argparse
import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.condense.config import CondenseConfig
from signhunter.condense.stage import condense
from signhunter.detect.stage import sign_here_score
from signhunter.evaluate.config import EvaluateConfig
from signhunter.evaluate.matching import FP, TP, distance_matrix
from signhunter.evaluate.stage import evaluate
from signhunter.evaluate.truth import truth_signs
from signhunter.io.segments import read_survey
from signhunter.tables import read_table
from signhunter.track.config import TrackConfig
from signhunter.track.images import image_loader, with_image_sizes
from signhunter.track.stage import track


def fp_kinds(matches: pd.DataFrame, truth: pd.DataFrame, radius_m: float) -> dict[str, int]:
    """Split the FPs of ``matches`` into duplicate / misplaced / phantom (module docstring)."""
    out = {"duplicate": 0, "misplaced": 0, "phantom": 0}
    taken = set(matches.loc[matches["outcome"] == TP, "truth_sign_id"].astype(str))
    for seg, fps in matches[matches["outcome"] == FP].groupby("segment"):
        t = truth[truth["segment"].astype(str) == str(seg)].reset_index(drop=True)
        if t.empty:
            out["phantom"] += len(fps)
            continue
        pred = fps.rename(columns={"pred_lat": "lat", "pred_lon": "lon"})
        d = distance_matrix(pred, t)
        for row in d:
            near = row <= radius_m
            if near.any() and t.loc[near, "sign_id"].astype(str).isin(taken).any():
                out["duplicate"] += 1
            elif (row <= 2 * radius_m).any():
                out["misplaced"] += 1
            else:
                out["phantom"] += 1
    return out


def grid(args) -> list[CondenseConfig]:
    """Every stitch radius with every filter (``count`` once per min-detections / single-score
    pair, ``confidence`` once per --min-confidence, None being the model's own threshold)."""
    base = CondenseConfig()
    out = []
    for stitch in args.stitch:
        cfg = replace(base, stitch_radius_m=stitch)
        if "none" in args.filters:
            out.append(replace(cfg, sign_filter="none"))
        if "count" in args.filters:
            for min_det, single in itertools.product(args.min_detections, args.single_min_score):
                out.append(
                    replace(
                        cfg, sign_filter="count", min_detections=min_det, single_min_score=single
                    )
                )
        if "confidence" in args.filters:
            for cut in args.min_confidence:
                out.append(
                    replace(
                        cfg,
                        sign_filter="confidence",
                        confidence_model=args.confidence_model,
                        min_confidence=cut,
                    )
                )
    return out


def describe(cfg: CondenseConfig) -> str:
    if cfg.sign_filter == "count":
        return f"count {cfg.min_detections} / {cfg.single_min_score:g}"
    if cfg.sign_filter == "confidence":
        cut = "model's" if cfg.min_confidence is None else f"{cfg.min_confidence:g}"
        return f"confidence ({cut})"
    return "none"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("segments", nargs="+", type=Path)
    ap.add_argument("--detections", type=Path, required=True)
    ap.add_argument("--cuts", nargs="+", type=float, default=[0.4, 0.5])
    ap.add_argument("--trackers", nargs="+", default=["geometric", "learned"])
    ap.add_argument("--stitch", nargs="+", type=float, default=[0.0, 8.0])
    ap.add_argument("--filters", nargs="+", default=["none", "count", "confidence"])
    ap.add_argument("--min-detections", nargs="+", type=int, default=[2])
    ap.add_argument("--single-min-score", nargs="+", type=float, default=[0.5])
    ap.add_argument(
        "--min-confidence",
        nargs="+",
        type=lambda v: None if v == "model" else float(v),
        default=[None],
        help="Confidence cuts to try ('model': the model's own threshold).",
    )
    ap.add_argument("--confidence-model", help="Sign-confidence JSON (default: the shipped one).")
    ap.add_argument("--similarity", help="Similarity network folder (default: the shipped one).")
    ap.add_argument("--radius", type=float, default=15.0)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()

    survey = read_survey(args.segments)
    names = [s.name for s in survey.segments]
    ann = survey.annotations[survey.annotations["segment"].isin(names)]
    truth = truth_signs(ann)
    roots = {k: str(Path(v).resolve()) for k, v in survey.roots.items()}
    low = read_table(args.detections, "detections")
    low = low[low["segment"].isin(names)].reset_index(drop=True)
    load, _ = image_loader(roots, None)
    ev = EvaluateConfig(radius_m=args.radius)
    print(f"{len(names)} segments, {len(truth)} truth signs, {len(low)} detections at the low cut")
    print(
        "\n| cut | tracker | stitch (m) | sign filter | F1 | TP | FP | FN | "
        "FP duplicate / misplaced / phantom |\n|---|---|---|---|---|---|---|---|---|"
    )
    rows = []
    for cut in args.cuts:
        dets = low[sign_here_score(low) >= cut].reset_index(drop=True)
        dets.attrs["signhunter"] = {"segments": roots}
        dets = with_image_sizes(dets, roots, None)
        for method in args.trackers:
            cfg_t = replace(TrackConfig(), method=method, model_dir=args.similarity)
            tracks = track(dets, cfg_t, load).table
            for cfg in grid(args):
                signs = condense(tracks, cfg).table
                result = evaluate(signs, ann, ev, names)
                m, matches = result.summary, result.table
                kinds = fp_kinds(matches, truth, args.radius)
                row = {
                    "cut": cut,
                    "tracker": method,
                    "stitch_m": cfg.stitch_radius_m,
                    "sign_filter": describe(cfg),
                    **{k: m[k] for k in ("f1", "tp", "fp", "fn", "error_mean_m")},
                    **kinds,
                }
                rows.append(row)
                f1 = "-" if m["f1"] is None else f"{m['f1']:.3f}"
                print(
                    f"| {cut} | {method} | {cfg.stitch_radius_m:g} | {describe(cfg)} | {f1} | "
                    f"{m['tp']} | {m['fp']} | {m['fn']} | {kinds['duplicate']} / "
                    f"{kinds['misplaced']} / {kinds['phantom']} |",
                    flush=True,
                )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=float))
    best = max(rows, key=lambda r: (r["f1"] or 0.0, -np.nan_to_num(r["error_mean_m"])))
    print(f"\nbest: {best}")


if __name__ == "__main__":
    main()
