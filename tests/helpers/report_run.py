"""A small hand-made run folder: two segments, four predicted and four truth signs.

seg_a (camera going north from 44.0, -73.0, 8 m per frame):
  truth T1 R1-1 (30 m N, 5 m E), T2 W1-1 (40 m N, 6 m W), T3 R1-1 (60 m N, 5 m E; missed: FN)
  pred  1 R1-1 = T1 + 2 m east (TP), 2 W1-1 = T2 + 3 m north (TP), 3 D3-1 at 20 m N 8 m E (FP)
seg_b (camera going east from 44.002, -73.0):
  truth T4 R2-1 (25 m ahead, 5 m right); pred 4 R2-1 = T4 + 4 m north (TP)
So TP 3, FP 1, FN 1; the GPS errors are about 2, 3 and 4 m.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from signhunter.geo import haversine_m, local_en_inverse
from signhunter.tables import write_table

FRAMES_PER_SEGMENT = 5
IMAGE_W, IMAGE_H = 640, 360
ORIGINS = {"seg_a": (44.0, -73.0, 0.0), "seg_b": (44.002, -73.0, 90.0)}


def _at(seg: str, east: float, north: float) -> tuple[float, float]:
    lat0, lon0, _ = ORIGINS[seg]
    lat, lon = local_en_inverse(lat0, lon0, east, north)
    return float(lat), float(lon)


# truth: id -> (segment, label, east, north)
TRUTH = {
    "T1": ("seg_a", "R1-1", 5.0, 30.0),
    "T2": ("seg_a", "W1-1", -6.0, 40.0),
    "T3": ("seg_a", "R1-1", 5.0, 60.0),
    "T4": ("seg_b", "R2-1", 25.0, -5.0),
}
# predictions: sign_id -> (segment, label, east, north, truth partner or None, frames seen)
PRED = {
    1: ("seg_a", "R1-1", 7.0, 30.0, "T1", (0, 1, 2)),
    2: ("seg_a", "W1-1", -6.0, 43.0, "T2", (1, 2, 3)),
    3: ("seg_a", "D3-1", 8.0, 20.0, None, (0, 1)),
    4: ("seg_b", "R2-1", 25.0, -1.0, "T4", (0, 1, 2)),
}


@dataclass
class Run:
    path: Path
    segments_root: Path
    n_pred: int = 4
    n_truth: int = 4
    tp: int = 3
    fp: int = 1
    fn: int = 1
    distances: dict = field(default_factory=dict)


def _frame(seg: str, frame: int) -> dict:
    """A frame's columns as the detections and annotations tables carry them: segment, image,
    frame and the camera pose (8 m a frame along the segment's heading)."""
    _, _, heading = ORIGINS[seg]
    step = 8.0 * frame
    east, north = (0.0, step) if heading == 0.0 else (step, 0.0)
    lat, lon = _at(seg, east, north)
    return {
        "segment": seg,
        "image": f"JPEGImages/{frame:06d}.jpg",
        "frame": frame,
        "camera_lat": lat,
        "camera_lon": lon,
        "camera_heading": heading,
    }


def _summary(tp: int, fp: int, fn: int, errors: list[float]) -> dict:
    e = np.asarray(errors, dtype=np.float64)
    return {
        "tp": tp,
        "fp": fp,
        "fn": fn,
        "precision": tp / (tp + fp) if tp + fp else None,
        "recall": tp / (tp + fn) if tp + fn else None,
        "f1": 2 * tp / (2 * tp + fp + fn) if 2 * tp + fp + fn else None,
        "error_mean_m": float(e.mean()) if len(e) else None,
        "error_std_m": float(e.std()) if len(e) else None,
        "error_median_m": float(np.median(e)) if len(e) else None,
        "error_p90_m": float(np.percentile(e, 90)) if len(e) else None,
    }


def build_run(
    root: Path,
    *,
    detections: bool = True,
    tracks: bool = True,
    matches: bool = True,
    metrics: bool = True,
    annotations: bool = False,
    images: bool = True,
    arts_truth: bool = False,
) -> Run:
    """Write the run folder ``root/run`` and the segment folders ``root/segments/<seg>``."""
    run_dir, seg_root = root / "run", root / "segments"
    run_dir.mkdir(parents=True)
    folders = {s: seg_root / s for s in ORIGINS}
    rng = np.random.default_rng(0)
    if images:
        for folder in folders.values():
            (folder / "JPEGImages").mkdir(parents=True)
            for f in range(FRAMES_PER_SEGMENT):
                # a sky-to-road gradient with noise: not a single colour, like a real frame
                y = np.linspace(0, 1, IMAGE_H)[:, None, None]
                img = np.array([200, 160, 120]) * (1 - y) + np.array([60, 60, 60]) * y
                img = img + rng.normal(0, 8, (IMAGE_H, IMAGE_W, 3))
                img = np.broadcast_to(img, (IMAGE_H, IMAGE_W, 3)).clip(0, 255).astype(np.uint8)
                cv2.imwrite(str(folder / "JPEGImages" / f"{f:06d}.jpg"), img)

    sign_rows, det_rows, ann_rows = [], [], []
    det_id = 0
    for sid, (seg, label, e, n, _, seen) in PRED.items():
        lat, lon = _at(seg, e, n)
        sign_rows.append(
            {
                "sign_id": sid,
                "segment": seg,
                "label": label,
                "lat": lat,
                "lon": lon,
                "score": 0.9,
                "n_detections": len(seen),
                "first_frame": min(seen),
                "last_frame": max(seen),
                "method": "weighted",
            }
        )
        for k, f in enumerate(seen):
            x1 = 100.0 + 120 * sid + 10 * k
            det_rows.append(
                {
                    "detection_id": det_id,
                    **_frame(seg, f),
                    "x1": x1,
                    "y1": 120.0,
                    "x2": x1 + 40,
                    "y2": 160.0,
                    "label": label,
                    "score": 0.8,
                    "forward_m": 20.0,
                    "left_m": -5.0,
                    "lat": lat,
                    "lon": lon,
                    "track_id": sid,
                }
            )
            det_id += 1
    for i, (tid, (seg, label, e, n)) in enumerate(TRUTH.items()):
        lat, lon = _at(seg, e, n)
        tx = 95.0 + 120 * (i + 1)  # beside the detections of its partner
        for f in (0, 1):
            ann_rows.append(
                {
                    **_frame(seg, f),
                    "width": IMAGE_W,
                    "height": IMAGE_H,
                    "sign_id": tid,
                    "label": label,
                    "x1": tx,
                    "y1": 115.0,
                    "x2": tx + 50,
                    "y2": 165.0,
                    "lat": lat,
                    "lon": lon,
                    "side": "right",
                    "assembly": False,
                }
            )
    if arts_truth:  # the segment folders' own ARTS annotations, as a survey holds them
        from signhunter.io.arts_xml import annotation_xml

        ann = pd.DataFrame(ann_rows)
        for (seg, image), g in ann.groupby(["segment", "image"]):
            folder = folders[seg] / "Annotations"
            folder.mkdir(parents=True, exist_ok=True)
            first = g.iloc[0]
            xml = annotation_xml(
                Path(image).name,
                IMAGE_W,
                IMAGE_H,
                first.camera_lat,
                first.camera_lon,
                first.camera_heading,
                g.to_dict("records"),
            )
            (folder / (Path(image).stem + ".xml")).write_bytes(xml)
    signs = pd.DataFrame(sign_rows)
    write_table(signs, run_dir / "signs.parquet", "signs")
    meta = {"segments": {s: str(f.resolve()) for s, f in folders.items()}}
    det = pd.DataFrame(det_rows)
    if detections:
        write_table(
            det.drop(columns="track_id"),
            run_dir / "detections.parquet",
            "detections",
            metadata=meta,
        )
    if tracks:
        write_table(det, run_dir / "tracks.parquet", "tracks", metadata=meta)
    if annotations:
        write_table(pd.DataFrame(ann_rows), run_dir / "annotations.parquet", "annotations")

    match_rows, distances = [], {}
    partnered = {p[4] for p in PRED.values() if p[4]}
    for sid, (seg, label, e, n, partner, _) in PRED.items():
        plat, plon = _at(seg, e, n)
        row = {
            "segment": seg,
            "pred_sign_id": sid,
            "pred_label": label,
            "pred_lat": plat,
            "pred_lon": plon,
            "truth_sign_id": None,
            "truth_label": None,
            "truth_lat": None,
            "truth_lon": None,
            "distance_m": None,
            "outcome": "FP",
        }
        if partner:
            _, tlabel, te, tn = TRUTH[partner]
            tlat, tlon = _at(seg, te, tn)
            d = float(haversine_m(plat, plon, tlat, tlon))
            distances[sid] = d
            row.update(
                truth_sign_id=partner,
                truth_label=tlabel,
                truth_lat=tlat,
                truth_lon=tlon,
                distance_m=d,
                outcome="TP",
            )
        match_rows.append(row)
    for tid, (seg, label, e, n) in TRUTH.items():
        if tid in partnered:
            continue
        tlat, tlon = _at(seg, e, n)
        match_rows.append(
            {
                "segment": seg,
                "outcome": "FN",
                "pred_sign_id": None,
                "pred_label": None,
                "pred_lat": None,
                "pred_lon": None,
                "truth_sign_id": tid,
                "truth_label": label,
                "truth_lat": tlat,
                "truth_lon": tlon,
                "distance_m": None,
            }
        )
    if matches:
        m = pd.DataFrame(match_rows).astype({"pred_sign_id": "Int64"})
        write_table(m, run_dir / "matches.parquet", "matches")
    if metrics:
        d = distances
        doc = _summary(3, 1, 1, [d[1], d[2], d[4]])
        doc["radius_m"] = 15.0
        doc["per_class"] = {
            "R1-1": _summary(1, 0, 1, [d[1]]),
            "W1-1": _summary(1, 0, 0, [d[2]]),
            "R2-1": _summary(1, 0, 0, [d[4]]),
            "D3-1": _summary(0, 1, 0, []),
        }
        doc["per_segment"] = {
            "seg_a": _summary(2, 1, 1, [d[1], d[2]]),
            "seg_b": _summary(1, 0, 0, [d[4]]),
        }
        (run_dir / "metrics.json").write_text(json.dumps(doc, indent=2))
    return Run(run_dir, seg_root, distances=distances)
