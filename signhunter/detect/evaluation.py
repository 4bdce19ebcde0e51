"""Detector figures: mAP@0.5 per class and overall (pycocotools), GPS error of true detections.

Input contract: ``detections`` a DETECTIONS table, ``annotations`` an ANNOTATIONS table (truth),
``frames`` a FRAMES table naming every scored image (images without signs count: detections
there are false positives). Boxes are 0-based pixel edges on both sides.

Class-agnostic figures (:func:`agnostic_figures`; every box is a "sign"): AP@0.5 overall and
per COCO size bucket, and recall / precision at ``detect``'s cut; they score box-only truth
(photographs without GPS) as well.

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
from signhunter.boxes import box_iou
from signhunter.io.boxsets import ignored

IOU = 0.5


def greedy_matches(det_boxes: np.ndarray, truth_boxes: np.ndarray, iou_min: float):
    """COCO's greedy rule: each detection in the given order (best score first) takes the unused
    truth box it overlaps most, if that IoU is at least ``iou_min``. ``[(det, truth), ...]``
    as row positions."""
    iou = box_iou(np.asarray(det_boxes, np.float64), np.asarray(truth_boxes, np.float64))
    return greedy_pairs(iou, iou_min)


SIZE_BUCKETS = {  # COCO's area ranges: boxes under 32 x 32 px, up to 96 x 96, larger
    "small": (0.0, 32.0**2),
    "medium": (32.0**2, 96.0**2),
    "large": (96.0**2, 1e10),
}


def _coco_precision(detections, annotations, frames, area_ranges: dict[str, tuple]):
    """pycocotools' COCOeval at IoU 0.5 and up to 100 detections per image over the given
    area ranges: ``(precision[T=1, R=101, K, A, M=1], labels by category, truth labels)``, or
    None without truth. Annotations with ``ignore`` set are COCO crowd regions: a detection on
    one is neither true nor false."""
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    keys = list(dict.fromkeys(zip(frames["segment"], frames["image"], strict=False)))
    image_id = {k: i + 1 for i, k in enumerate(keys)}
    crowd = ignored(annotations)
    labels = sorted(set(annotations["label"]) | set(detections["label"]))
    cat_id = {c: i + 1 for i, c in enumerate(labels)}

    def entries(df, crowd, score):
        out = []
        for n, r in enumerate(df.itertuples(index=False)):
            k = (r.segment, r.image)
            if k not in image_id:
                continue
            w, h = float(r.x2 - r.x1), float(r.y2 - r.y1)
            e = {
                "id": len(out) + 1,
                "image_id": image_id[k],
                "category_id": cat_id[r.label],
                "bbox": [float(r.x1), float(r.y1), w, h],
                "area": w * h,
                "iscrowd": int(crowd[n]),
            }
            if score:
                e["score"] = float(r.score)
            out.append(e)
        return out

    gt_anns = entries(annotations, crowd, False)
    if not any(not a["iscrowd"] for a in gt_anns):
        return None
    dt_anns = entries(detections, np.zeros(len(detections), bool), True)
    with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints its progress
        images = [{"id": i} for i in image_id.values()]
        categories = [{"id": i, "name": c} for c, i in cat_id.items()]
        gt = COCO()
        gt.dataset = {"images": images, "categories": categories, "annotations": gt_anns}
        gt.createIndex()
        dt = COCO()
        dt.dataset = {"images": images, "categories": categories, "annotations": dt_anns}
        dt.createIndex()
        ev = COCOeval(gt, dt, "bbox")
        ev.params.iouThrs = np.array([IOU])
        ev.params.maxDets = [100]
        ev.params.areaRng = [list(r) for r in area_ranges.values()]
        ev.params.areaRngLbl = list(area_ranges)
        ev.evaluate()
        ev.accumulate()
    truth_labels = set(annotations.loc[~crowd, "label"])
    return ev.eval["precision"], [labels[c - 1] for c in ev.params.catIds], truth_labels


def _ap(p: np.ndarray) -> float:
    """A 101-point interpolated precision curve's mean (-1 entries: recall never reached)."""
    return float(np.mean(np.where(p > -1, p, 0.0)))


def mean_average_precision(detections, annotations, frames) -> dict:
    """``{"map50": float, "per_class": {label: AP}}`` (NaN-free: classes without truth omitted)."""
    per_class = {}
    res = _coco_precision(detections, annotations, frames, {"all": (0.0, 1e10)})
    if res is not None:
        precision, labels, truth_labels = res
        for k, label in enumerate(labels):
            if label in truth_labels:
                per_class[label] = _ap(precision[0, :, k, 0, 0])
    overall = float(np.mean(list(per_class.values()))) if per_class else 0.0
    return {"map50": overall, "per_class": dict(sorted(per_class.items()))}


def agnostic_figures(detections, annotations, frames, cut: float) -> dict:
    """Class-agnostic figures, every box a "sign" ranked by its "a sign is here" score (what
    ``detect --score-threshold`` cuts): AP@0.5 overall and per size bucket (:data:`SIZE_BUCKETS`,
    by the truth box's area; a bucket without truth is None), and the recall and precision of
    the detections that ``cut`` keeps, matched by COCO's greedy rule at IoU 0.5. Ignore boxes
    count as neither truth nor background."""
    from signhunter.detect.stage import sign_here_score

    sign = "sign"
    # ranked by "a sign is here" (det_score x sign_score of a two-stage table): the class
    # factor of ``score`` says which sign, not whether there is one
    dets = (
        detections.assign(label=sign, score=sign_here_score(detections))
        if len(detections)
        else detections.assign(label=sign)
    )
    ann = annotations.assign(label=sign)
    ranges = {"all": (0.0, 1e10), **SIZE_BUCKETS}
    res = _coco_precision(dets, ann, frames, ranges)
    truth = ann[~ignored(ann)]
    area = ((truth["x2"] - truth["x1"]) * (truth["y2"] - truth["y1"])).to_numpy(np.float64)
    buckets = {}
    for a, (name, (lo, hi)) in enumerate(ranges.items()):
        n = int(len(truth)) if name == "all" else int(((area >= lo) & (area < hi)).sum())
        ap = None if res is None or n == 0 else _ap(res[0][0, :, 0, a, 0])
        buckets[name] = {"ap50": ap, "n_truth": n}
    keys = set(zip(frames["segment"], frames["image"], strict=False))
    scored = np.array([k in keys for k in zip(dets["segment"], dets["image"], strict=False)], bool)
    kept = dets[scored & (dets["score"].to_numpy() >= cut)] if len(dets) else dets
    tp = on_ignore = 0
    tgroups = {k: g for k, g in ann.groupby(["segment", "image"], sort=False)}
    cols = ["x1", "y1", "x2", "y2"]
    for key, dg in kept.groupby(["segment", "image"], sort=False):
        tg = tgroups.get(key)
        if tg is None:
            continue
        dg = dg.sort_values("score", ascending=False, kind="stable")
        crowd = ignored(tg)
        pairs = greedy_matches(dg[cols].to_numpy(), tg[cols].to_numpy()[~crowd], IOU)
        tp += len(pairs)
        matched = {i for i, _ in pairs}
        rest = [i for i in range(len(dg)) if i not in matched]
        if rest and crowd.any():  # COCO's rule: an unmatched detection on a crowd is not false
            iou = box_iou(dg[cols].to_numpy()[rest], tg[cols].to_numpy()[crowd])
            on_ignore += int((iou.max(axis=1) >= IOU).sum())
    counted = len(kept) - on_ignore
    return {
        "ap50": buckets["all"]["ap50"] or 0.0,
        "by_size": {k: v for k, v in buckets.items() if k != "all"},
        "cut": float(cut),
        "n_kept": int(counted),
        "n_truth": int(len(truth)),
        "true_kept": int(tp),
        "recall": float(tp / len(truth)) if len(truth) else None,
        "precision": float(tp / counted) if counted else None,
    }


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
    errors = errors[np.isfinite(errors)]  # a box-only truth has no position to miss
    if len(errors) == 0:
        return {"n": 0, "median_m": None, "mean_m": None, "p90_m": None}
    return {
        "n": int(len(errors)),
        "median_m": float(np.median(errors)),
        "mean_m": float(np.mean(errors)),
        "p90_m": float(np.percentile(errors, 90)),
    }


def evaluate_detections(detections, annotations, frames, cut: float | None = None) -> dict:
    """The detector's figures as a JSON-ready dict (see the module docstring), and under
    ``agnostic`` the class-agnostic ones of :func:`agnostic_figures` at ``cut`` (default:
    ``detect``'s score threshold)."""
    from signhunter.detect.config import DetectConfig

    agnostic = agnostic_figures(
        detections, annotations, frames, DetectConfig().score_threshold if cut is None else cut
    )
    annotations = annotations[~ignored(annotations)]  # the per-class figures: truth alone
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
        "agnostic": agnostic,
        "per_class": per_class,
    }
