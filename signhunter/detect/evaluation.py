"""Detector figures: mAP@0.5 per class and overall (pycocotools), GPS error of true detections.

Input contract: ``detections`` a DETECTIONS table, ``annotations`` an ANNOTATIONS table (truth),
``frames`` a FRAMES table naming every scored image (images without signs count: detections
there are false positives). Boxes are 0-based pixel edges on both sides.

mAP: pycocotools' COCOeval (the reference implementation) at the single IoU threshold 0.5, up to
100 detections per image, all areas; a class's AP is the mean of its 101-point interpolated
precision; the overall mAP is the mean over the classes that have truth.

GPS error: each detection is matched greedily by score to the unmatched truth box of the same
class in the same image with the highest IoU >= 0.5 (COCO's rule); for every such true detection,
the Haversine distance (R = 6,371,000 m, as the paper's Results) between its predicted ``lat, lon``
and the annotated sign's; reported per class and overall (median, mean, count).
"""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pandas as pd

from signhunter.assignment import greedy_pairs

IOU = 0.5


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ix1 = np.maximum(a[:, None, 0], b[None, :, 0])
    iy1 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix2 = np.minimum(a[:, None, 2], b[None, :, 2])
    iy2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix2 - ix1, 0, None) * np.clip(iy2 - iy1, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-9)


def greedy_matches(det_boxes: np.ndarray, truth_boxes: np.ndarray, iou_min: float):
    """COCO's greedy rule: each detection in the given order (best score first) takes the unused
    truth box it overlaps most, if that IoU is at least ``iou_min``. ``[(det, truth), ...]``
    as row positions."""
    iou = _iou(np.asarray(det_boxes, np.float64), np.asarray(truth_boxes, np.float64))
    return greedy_pairs(iou, iou_min)


def mean_average_precision(detections, annotations, frames) -> dict:
    """``{"map50": float, "per_class": {label: AP}}`` (NaN-free: classes without truth omitted)."""
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    keys = list(dict.fromkeys(zip(frames["segment"], frames["image"], strict=False)))
    image_id = {k: i + 1 for i, k in enumerate(keys)}
    labels = sorted(set(annotations["label"]) | set(detections["label"]))
    cat_id = {c: i + 1 for i, c in enumerate(labels)}
    gt_anns = []
    for n, r in enumerate(annotations.itertuples(index=False)):
        k = (r.segment, r.image)
        if k not in image_id:
            continue
        w, h = float(r.x2 - r.x1), float(r.y2 - r.y1)
        gt_anns.append(
            {
                "id": n + 1,
                "image_id": image_id[k],
                "category_id": cat_id[r.label],
                "bbox": [float(r.x1), float(r.y1), w, h],
                "area": w * h,
                "iscrowd": 0,
            }
        )
    dt_anns = []
    for r in detections.itertuples(index=False):
        k = (r.segment, r.image)
        if k not in image_id:
            continue
        w, h = float(r.x2 - r.x1), float(r.y2 - r.y1)
        dt_anns.append(
            {
                "id": len(dt_anns) + 1,
                "image_id": image_id[k],
                "category_id": cat_id[r.label],
                "bbox": [float(r.x1), float(r.y1), w, h],
                "area": w * h,
                "score": float(r.score),
                "iscrowd": 0,
            }
        )
    per_class = {}
    if gt_anns:
        with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints its progress
            gt = COCO()
            gt.dataset = {
                "images": [{"id": i} for i in image_id.values()],
                "categories": [{"id": i, "name": c} for c, i in cat_id.items()],
                "annotations": gt_anns,
            }
            gt.createIndex()
            dt = COCO()
            dt.dataset = {
                "images": gt.dataset["images"],
                "categories": gt.dataset["categories"],
                "annotations": dt_anns,
            }
            dt.createIndex()
            ev = COCOeval(gt, dt, "bbox")
            ev.params.iouThrs = np.array([IOU])
            ev.params.maxDets = [100]
            ev.params.areaRng = [[0, 1e10]]
            ev.params.areaRngLbl = ["all"]
            ev.evaluate()
            ev.accumulate()
        precision = ev.eval["precision"]  # [T=1, R=101, K, A=1, M=1]
        truth_labels = set(annotations["label"])
        for k, cid in enumerate(ev.params.catIds):
            label = labels[cid - 1]
            if label not in truth_labels:
                continue
            p = precision[0, :, k, 0, 0]
            per_class[label] = float(np.mean(np.where(p > -1, p, 0.0)))
    overall = float(np.mean(list(per_class.values()))) if per_class else 0.0
    return {"map50": overall, "per_class": dict(sorted(per_class.items()))}


def true_detections(detections, annotations) -> pd.DataFrame:
    """Each true detection (COCO's greedy rule at IoU 0.5) with its truth sign and GPS error."""
    from signhunter.geo import haversine_m

    rows = []
    truth = annotations.groupby(["segment", "image", "label"], sort=False)
    tgroups = {k: g for k, g in truth}
    for key, dg in detections.groupby(["segment", "image", "label"], sort=False):
        tg = tgroups.get(key)
        if tg is None:
            continue
        dg = dg.sort_values("score", ascending=False, kind="stable")
        cols = ["x1", "y1", "x2", "y2"]
        for i, j in greedy_matches(dg[cols].to_numpy(), tg[cols].to_numpy(), IOU):
            d, t = dg.iloc[i], tg.iloc[j]
            rows.append(
                {
                    "detection_id": int(d["detection_id"]),
                    "segment": key[0],
                    "image": key[1],
                    "label": key[2],
                    "sign_id": t["sign_id"],
                    "pred_lat": d["lat"],
                    "pred_lon": d["lon"],
                    "truth_lat": t["lat"],
                    "truth_lon": t["lon"],
                }
            )
    df = pd.DataFrame(
        rows,
        columns=[
            "detection_id",
            "segment",
            "image",
            "label",
            "sign_id",
            "pred_lat",
            "pred_lon",
            "truth_lat",
            "truth_lon",
        ],
    )
    df["error_m"] = (
        haversine_m(
            df["pred_lat"].to_numpy(np.float64),
            df["pred_lon"].to_numpy(np.float64),
            df["truth_lat"].to_numpy(np.float64),
            df["truth_lon"].to_numpy(np.float64),
        )
        if len(df)
        else []
    )
    return df


def _stats(errors: np.ndarray) -> dict:
    if len(errors) == 0:
        return {"n": 0, "median_m": None, "mean_m": None, "p90_m": None}
    return {
        "n": int(len(errors)),
        "median_m": float(np.median(errors)),
        "mean_m": float(np.mean(errors)),
        "p90_m": float(np.percentile(errors, 90)),
    }


def evaluate_detections(detections, annotations, frames) -> dict:
    """The detector's figures as a JSON-ready dict (see the module docstring)."""
    ap = mean_average_precision(detections, annotations, frames)
    tp = true_detections(detections, annotations)
    per_class = {}
    for label in sorted(set(annotations["label"])):
        e = tp.loc[tp["label"] == label, "error_m"].to_numpy(np.float64)
        per_class[label] = {
            "ap50": ap["per_class"].get(label, 0.0),
            "gps_error": _stats(e),
            "n_truth": int((annotations["label"] == label).sum()),
        }
    return {
        "map50": ap["map50"],
        "n_frames": int(len(frames)),
        "n_detections": int(len(detections)),
        "n_truth": int(len(annotations)),
        "n_true_detections": int(len(tp)),
        "gps_error": _stats(tp["error_m"].to_numpy(np.float64)),
        "per_class": per_class,
    }
