"""Tracking metrics of a tracks table against the annotations (truth).

Each frame's detections are matched to that frame's annotations by box IoU (one-to-one, IoU
>= ``iou_threshold``, through :func:`signhunter.assignment.assign` on ``1 - IoU``); a matched
detection's truth is the annotation's ``sign_id``. Then, per segment and frame:

* **IDF1, MOTA** (and MOTP, ID switches, fragmentations, misses, false positives) from
  py-motmetrics (``motmetrics``), with ``1 - IoU`` as the distance and pairs under the IoU
  threshold forbidden; one accumulator per segment, summed over segments ("OVERALL").
* **HOTA, DetA, AssA** (Luiten et al., IJCV 2021) computed here following TrackEval's HOTA
  (global alignment score, Hungarian per frame on ``alignment * IoU``, averaged over
  alpha = 0.05 .. 0.95); pinned to TrackEval 1.3.0 by a test (tests/track/test_mot.py).
  motmetrics 1.4.0, the current release, has no HOTA, and TrackEval's package pulls GUI
  OpenCV and matplotlib into the environment, so it is not a dependency.

With oracle detections (every annotation detected once) misses and false positives are zero
and MOTA only counts identity switches; IDF1 and AssA are then the figures that rank trackers.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.assignment import assign
from signhunter.boxes import box_iou

ALPHAS = np.arange(0.05, 0.99, 0.05)
_BOX = ["x1", "y1", "x2", "y2"]


def _frames(tracks: pd.DataFrame, annotations: pd.DataFrame):
    """Yield ``(segment, frame, truth_rows, track_rows, iou)`` for each frame of either table."""
    t_groups = tracks.groupby(["segment", "frame"], sort=False).indices
    a_groups = annotations.groupby(["segment", "frame"], sort=False).indices
    keys = sorted(set(t_groups) | set(a_groups), key=lambda k: (str(k[0]), int(k[1])))
    empty = np.zeros(0, np.int64)
    a_box = annotations[_BOX].to_numpy(np.float64)
    t_box = tracks[_BOX].to_numpy(np.float64)
    for key in keys:
        ar, tr = a_groups.get(key, empty), t_groups.get(key, empty)
        yield key[0], key[1], ar, tr, box_iou(a_box[ar], t_box[tr])


def truth_sign_ids(
    tracks: pd.DataFrame, annotations: pd.DataFrame, iou_threshold: float = 0.5
) -> np.ndarray:
    """For each row of ``tracks`` (or detections): the matched annotation's sign_id, or None."""
    tracks = tracks.reset_index(drop=True)
    annotations = annotations.reset_index(drop=True)
    out = np.full(len(tracks), None, dtype=object)
    sign = annotations["sign_id"].astype(str).to_numpy(object)
    for _, _, ar, tr, iou in _frames(tracks, annotations):
        if len(ar) and len(tr):
            r, c = assign(1.0 - iou, 1.0 - iou_threshold)
            out[tr[c]] = sign[ar[r]]
    return out


def tracking_metrics(
    tracks: pd.DataFrame, annotations: pd.DataFrame, iou_threshold: float = 0.5
) -> dict:
    """IDF1, MOTA, MOTP, HOTA, DetA, AssA and counts of ``tracks`` against ``annotations``."""
    import motmetrics as mm

    tracks = tracks.reset_index(drop=True)
    annotations = annotations.reset_index(drop=True)
    gt_codes = {s: i for i, s in enumerate(sorted(set(map(str, annotations["sign_id"]))))}
    gt = np.array([gt_codes[str(s)] for s in annotations["sign_id"]], np.int64)
    hyp = tracks["track_id"].to_numpy(np.int64) if len(tracks) else np.zeros(0, np.int64)
    accs, names = {}, []
    hota_frames = []
    for segment, frame, ar, tr, iou in _frames(tracks, annotations):
        acc = accs.get(segment)
        if acc is None:
            acc = accs[segment] = mm.MOTAccumulator(auto_id=False)
            names.append(segment)
        dist = np.where(iou >= iou_threshold, 1.0 - iou, np.nan)
        acc.update(gt[ar].tolist(), hyp[tr].tolist(), dist, frameid=int(frame))
        hota_frames.append((gt[ar], hyp[tr], np.where(iou >= iou_threshold, iou, 0.0)))
    result = {
        "truth_signs": len(gt_codes),
        "tracks": int(len(np.unique(hyp))),
        "detections": int(len(tracks)),
        "annotations": int(len(annotations)),
    }
    if not accs:
        return result | {"idf1": None, "mota": None, "hota": None}
    mh = mm.metrics.create()
    wanted = [
        "idf1",
        "idp",
        "idr",
        "mota",
        "motp",
        "num_switches",
        "num_fragmentations",
        "num_false_positives",
        "num_misses",
        "mostly_tracked",
    ]
    summary = mh.compute_many(
        [accs[n] for n in names], metrics=wanted, names=names, generate_overall=True
    )
    overall = summary.loc["OVERALL"]
    for k in wanted:
        v = overall[k]
        result[k] = (
            None if pd.isna(v) else (int(v) if k.startswith(("num_", "mostly")) else float(v))
        )
    result |= hota(hota_frames)
    return result


def hota(frames) -> dict:
    """HOTA, DetA, AssA over ``frames``: a list of (gt_ids, tracker_ids, similarity) per frame.

    Ids are any integers; ``similarity`` (len(gt), len(tr)) in [0, 1]. TrackEval's algorithm.
    """
    gt_u = np.unique(np.concatenate([f[0] for f in frames])) if frames else np.zeros(0, np.int64)
    tr_u = np.unique(np.concatenate([f[1] for f in frames])) if frames else np.zeros(0, np.int64)
    n_gt_dets = sum(len(f[0]) for f in frames)
    n_tr_dets = sum(len(f[1]) for f in frames)
    if n_gt_dets == 0 or n_tr_dets == 0:
        return {"hota": 0.0, "deta": 0.0, "assa": 0.0}
    frames = [(np.searchsorted(gt_u, g), np.searchsorted(tr_u, t), s) for g, t, s in frames]
    ng, nt = len(gt_u), len(tr_u)
    potential = np.zeros((ng, nt))
    gt_count = np.zeros((ng, 1))
    tr_count = np.zeros((1, nt))
    for g, t, sim in frames:
        if len(g) and len(t):
            denom = sim.sum(0)[None, :] + sim.sum(1)[:, None] - sim
            sim_iou = np.where(denom > np.finfo(float).eps, sim / np.where(denom > 0, denom, 1), 0)
            potential[g[:, None], t[None, :]] += sim_iou
        gt_count[g] += 1
        tr_count[0, t] += 1
    alignment = potential / (gt_count + tr_count - potential)
    from scipy.optimize import linear_sum_assignment

    tp = np.zeros(len(ALPHAS))
    matches = np.zeros((len(ALPHAS), ng, nt))
    for g, t, sim in frames:
        if not (len(g) and len(t)):
            continue
        score = alignment[g[:, None], t[None, :]] * sim
        r, c = linear_sum_assignment(-score)
        for a, alpha in enumerate(ALPHAS):
            ok = sim[r, c] >= alpha - np.finfo(float).eps
            tp[a] += ok.sum()
            matches[a, g[r[ok]], t[c[ok]]] += 1
    fn = n_gt_dets - tp
    fp = n_tr_dets - tp
    deta = tp / np.maximum(tp + fn + fp, 1)
    assa = np.zeros(len(ALPHAS))
    for a in range(len(ALPHAS)):
        m = matches[a]
        ass_iou = m / np.maximum(gt_count + tr_count - m, 1)
        assa[a] = (m * ass_iou).sum() / max(tp[a], 1)
    h = np.sqrt(deta * assa)
    return {"hota": float(h.mean()), "deta": float(deta.mean()), "assa": float(assa.mean())}
