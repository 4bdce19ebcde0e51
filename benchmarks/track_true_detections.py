"""Tracking on the detector's *true* detections: association alone, with detection taken out.

    .venv/bin/python -m benchmarks.track_true_detections DETECTIONS.parquet SURVEY_DIR
        [--method learned --method geometric ...] [--max-gap 2] [--no-assemblies]
        [--stitch-radius 0] [--motion-weight 0] [--motion-support 3] [--no-parallax-gate]
        [--out report.json]

The detections table (e.g. ``signhunter detect SURVEY_DIR -o d.parquet``) is cut to the rows that
match an annotation of their frame (IoU >= 0.5, one-to-one, :func:`truth_sign_ids`), and the
annotations to the ones matched, so misses and false detections are out and what is left scores
only the joining: IDF1, HOTA/AssA, identity switches, and tracks per sign (distinct track ids over
distinct signs among the kept detections; 1.0 is perfect, more is fragmentation). Issue bar:
IDF1 >= 0.85 and at most 1.2 tracks per sign. Prints JSON; docs/results.md quotes it.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np


def true_detections(detections, annotations):
    """``(detections, annotations)`` cut to the matched pairs (each keeps its own columns)."""
    from signhunter.track.mot import truth_sign_ids

    dets = detections.reset_index(drop=True)
    sign = truth_sign_ids(dets, annotations)
    keep = np.array([s is not None for s in sign], bool)
    kept = dets[keep].reset_index(drop=True)
    kept.attrs = dict(detections.attrs)
    # only the annotations a kept detection matched: the others are misses, not joins
    matched = set(zip(kept["segment"], kept["frame"].astype(int), sign[keep], strict=True))
    keys = zip(
        annotations["segment"],
        annotations["frame"].astype(int),
        annotations["sign_id"].astype(str),
        strict=True,
    )
    return kept, annotations[[k in matched for k in keys]].reset_index(drop=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("detections", type=Path)
    p.add_argument("survey", type=Path)
    p.add_argument("--method", action="append", help="tracker(s); default: learned, geometric")
    p.add_argument("--max-gap", type=int, default=None, help="default: the tracker's default")
    p.add_argument("--no-assemblies", action="store_true", help="the pairing alone, no layout")
    p.add_argument("--stitch-radius", type=float, default=None, help="0: no stitching")
    p.add_argument(
        "--motion-weight", type=float, default=None, help="0: the image's motion not used"
    )
    p.add_argument("--motion-support", type=int, default=None, help="default: the tracker's")
    p.add_argument(
        "--no-parallax-gate", action="store_true", help="pairs a still sign cannot show allowed"
    )
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", type=Path)
    a = p.parse_args(argv)

    import torch

    from signhunter.io.images import read_image
    from signhunter.io.segments import read_survey
    from signhunter.tables import read_table
    from signhunter.track.config import TrackConfig
    from signhunter.track.mot import tracking_metrics
    from signhunter.track.stage import track

    torch.set_num_threads(a.threads)
    survey = read_survey([a.survey])
    dets, ann = true_detections(read_table(a.detections, "detections"), survey.annotations)

    def load(segment, image):
        return read_image(Path(survey.roots[segment]) / image)

    report = {
        "config": {
            "assemblies": not a.no_assemblies,
            "stitch_radius": a.stitch_radius,
            "motion_weight": a.motion_weight,
            "motion_support": a.motion_support,
            "parallax_gate": not a.no_parallax_gate,
        },
        "detections": str(a.detections),
        "survey": str(a.survey),
        "true_detections": int(len(dets)),
        "signs": int(ann["sign_id"].nunique()),
        "methods": {},
    }
    for method in a.method or ["learned", "geometric"]:
        cfg = TrackConfig(method=method, assemblies=not a.no_assemblies)
        if a.max_gap is not None:
            cfg = replace(cfg, max_gap=a.max_gap)
        if a.stitch_radius is not None:
            cfg = replace(cfg, stitch_radius_m=a.stitch_radius)
        if a.motion_weight is not None:
            cfg = replace(cfg, motion_weight=a.motion_weight)
        if a.motion_support is not None:
            cfg = replace(cfg, motion_support=a.motion_support)
        if a.no_parallax_gate:
            cfg = replace(cfg, parallax_gate=False)
        start = time.perf_counter()
        out = track(dets, cfg, load).table
        seconds = time.perf_counter() - start
        m = tracking_metrics(out, ann)
        report["methods"][method] = {
            k: (round(m[k], 4) if isinstance(m[k], float) else m[k])
            for k in ("idf1", "hota", "assa", "num_switches", "tracks", "truth_signs")
        } | {
            "tracks_per_sign": round(m["tracks"] / max(m["truth_signs"], 1), 3),
            "seconds": round(seconds, 1),
        }
    text = json.dumps(report, indent=2)
    if a.out:
        a.out.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
