"""One-to-one matching of predicted and truth signs, within a radius, segment by segment.

Within each segment, a prediction and a truth sign may pair when their Haversine distance is
at most the radius (and, with ``match_class``, their labels agree). Among all one-to-one
pairings of allowed pairs, the one with the most pairs and then the least total cost is taken
(:func:`signhunter.assignment.assign`, the helper the tracker uses): the cost of a pair is its
distance plus ``label_cost_m`` when the labels disagree. Greedy nearest-first matching can pair
fewer: a prediction between two truth signs may take the one that a second prediction could
only reach.

Why a label cost: the signs of one post (a street name over a stop sign) stand within a metre
or two of each other, and their predictions a few metres off; by distance alone the two pairs
are a coin toss, and half of them swap (on data/val, 0.74 of the true positives kept their
label by distance alone, 0.92 with a 3 m label cost). The number of pairs, and so TP/FP/FN
and F1, never depends on it: only which truth sign a prediction pairs with.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.assignment import assign
from signhunter.geo import haversine_m
from signhunter.tables import MATCHES

TP, FP, FN = "TP", "FP", "FN"
# beyond the declared ``matches`` columns: the distance to the nearest sign on the other side
# in the same segment (matched or not; NaN when there is none), and for a TP whether the labels
# agree (null otherwise)
EXTRA_COLUMNS = ("nearest_m", "label_match")


def distance_matrix(pred: pd.DataFrame, truth: pd.DataFrame) -> np.ndarray:
    """(n_pred, n_truth) Haversine distances in metres."""
    if pred.empty or truth.empty:
        return np.zeros((len(pred), len(truth)))
    return haversine_m(
        pred["lat"].to_numpy(np.float64)[:, None],
        pred["lon"].to_numpy(np.float64)[:, None],
        truth["lat"].to_numpy(np.float64)[None, :],
        truth["lon"].to_numpy(np.float64)[None, :],
    )


def _row(segment, outcome, p=None, t=None, distance=np.nan, nearest=np.nan):
    return {
        "segment": segment,
        "outcome": outcome,
        "pred_sign_id": None if p is None else int(p["sign_id"]),
        "pred_label": None if p is None else str(p["label"]),
        "pred_lat": np.nan if p is None else float(p["lat"]),
        "pred_lon": np.nan if p is None else float(p["lon"]),
        "truth_sign_id": None if t is None else str(t["sign_id"]),
        "truth_label": None if t is None else str(t["label"]),
        "truth_lat": np.nan if t is None else float(t["lat"]),
        "truth_lon": np.nan if t is None else float(t["lon"]),
        "distance_m": float(distance),
        "nearest_m": float(nearest),
        "label_match": (str(p["label"]) == str(t["label"])) if outcome == TP else None,
    }


def match_segment(
    segment: str,
    pred: pd.DataFrame,
    truth: pd.DataFrame,
    radius_m: float,
    match_class: bool,
    label_cost_m: float = 0.0,
) -> list[dict]:
    """The matches rows of one segment: TPs in prediction order, then FPs, then FNs."""
    pred, truth = pred.reset_index(drop=True), truth.reset_index(drop=True)
    dist = distance_matrix(pred, truth)
    cost = np.where(dist <= radius_m, dist, np.nan)  # farther: forbidden
    if cost.size:
        same = pred["label"].to_numpy(object)[:, None] == truth["label"].to_numpy(object)[None, :]
        if match_class:
            cost[~same] = np.nan
        cost = cost + label_cost_m * ~same
    rows, cols = assign(cost, cutoff=radius_m + label_cost_m)
    near_p = dist.min(axis=1) if dist.shape[1] else np.full(len(pred), np.nan)
    near_t = dist.min(axis=0) if dist.shape[0] else np.full(len(truth), np.nan)
    out = [
        _row(segment, TP, pred.iloc[i], truth.iloc[j], dist[i, j], near_p[i])
        for i, j in zip(rows, cols, strict=True)
    ]
    matched_p, matched_t = set(rows.tolist()), set(cols.tolist())
    out += [
        _row(segment, FP, p=pred.iloc[i], nearest=near_p[i])
        for i in range(len(pred))
        if i not in matched_p
    ]
    out += [
        _row(segment, FN, t=truth.iloc[j], nearest=near_t[j])
        for j in range(len(truth))
        if j not in matched_t
    ]
    return out


def empty_matches() -> pd.DataFrame:
    return _frame([])


def _frame(rows: list[dict]) -> pd.DataFrame:
    cols = MATCHES.names + list(EXTRA_COLUMNS)
    df = pd.DataFrame(rows, columns=cols)
    df["pred_sign_id"] = df["pred_sign_id"].astype("Int64")
    for c in ("pred_lat", "pred_lon", "truth_lat", "truth_lon", "distance_m", "nearest_m"):
        df[c] = df[c].astype(np.float64)
    for c in ("segment", "outcome", "pred_label", "truth_sign_id", "truth_label"):
        df[c] = df[c].astype(object)
    df["label_match"] = df["label_match"].astype("boolean")
    return df


def match_signs(
    pred: pd.DataFrame,
    truth: pd.DataFrame,
    radius_m: float,
    match_class: bool = False,
    label_cost_m: float = 0.0,
) -> pd.DataFrame:
    """Match ``pred`` (a ``signs`` table) to ``truth`` (from :func:`truth_signs`), per segment.

    Returns a ``matches`` table (tables.MATCHES plus :data:`EXTRA_COLUMNS`): one row per TP pair,
    per unmatched prediction (FP) and per unmatched truth sign (FN); ``distance_m`` is the
    Haversine distance of a TP pair (NaN otherwise). Segments in sorted order. A prediction in a
    segment the truth lacks is an FP (the caller reports those segments).
    """
    segments = sorted(set(map(str, pred["segment"])) | set(map(str, truth["segment"])))
    p_groups = {str(k): g for k, g in pred.groupby("segment", sort=False)} if len(pred) else {}
    t_groups = {str(k): g for k, g in truth.groupby("segment", sort=False)} if len(truth) else {}
    rows: list[dict] = []
    for seg in segments:
        rows += match_segment(
            seg,
            p_groups.get(seg, pred.iloc[:0]),
            t_groups.get(seg, truth.iloc[:0]),
            radius_m,
            match_class,
            label_cost_m,
        )
    return _frame(rows)
