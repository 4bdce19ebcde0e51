"""Counts, precision, recall, F1 and GPS error statistics from a ``matches`` table.

Definitions (the paper, Results "Tracker"): a TP is a prediction matched to a truth sign
within the radius, an FP a prediction left unmatched, an FN a truth sign left unmatched.

    precision = TP / (TP + FP)        recall = TP / (TP + FN)
    F1        = 2 TP / (2 TP + FP + FN)   (the harmonic mean of the two where both exist)

A ratio whose denominator is zero is undefined and reported as ``None`` (``null`` in JSON),
never as 0 or 1: no predictions has no precision, no truth signs has no recall. F1 is then
still defined when anything was predicted or annotated (with predictions but no truth, F1 =
0). The error statistics are over the TPs' Haversine distances (metres): mean, standard
deviation (population, ddof = 0, so a single TP has 0), median and 90th percentile (linear
interpolation); ``None`` without TPs. ``label_accuracy`` is the share of TPs whose predicted
label equals the truth label (meaningful in the default class-agnostic matching); the
inventory's figures (side, facing, ellipses, posts; ``label_confusion`` overall only) are
defined in :mod:`signhunter.evaluate.inventory`.

Per class, TPs and FNs count under the truth sign's label and FPs under the predicted label,
so per-class recall is over the truth signs of that class.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from signhunter.evaluate.inventory import RATIO_KEYS as INVENTORY_RATIO_KEYS
from signhunter.evaluate.inventory import inventory_summary, label_confusion
from signhunter.evaluate.matching import FN, FP, TP

RATIO_KEYS = ("precision", "recall", "f1", "label_accuracy") + INVENTORY_RATIO_KEYS
METRE_KEYS = ("error_mean_m", "error_std_m", "error_median_m", "error_p90_m")


def _ratio(num: float, den: float) -> float | None:
    return None if den == 0 else float(num) / float(den)


def summarize(matches: pd.DataFrame) -> dict:
    """Counts, ratios and error statistics of a set of matches rows."""
    outcome = matches["outcome"]
    tp, fp, fn = (int((outcome == k).sum()) for k in (TP, FP, FN))
    errors = matches.loc[outcome == TP, "distance_m"].to_numpy(np.float64)
    stats: dict = dict.fromkeys(METRE_KEYS)
    if len(errors):
        stats = {
            "error_mean_m": float(errors.mean()),
            "error_std_m": float(errors.std(ddof=0)),
            "error_median_m": float(np.median(errors)),
            "error_p90_m": float(np.percentile(errors, 90)),
        }
    label_ok = matches.loc[outcome == TP, "label_match"]
    return {
        "tp": tp,
        "fp": fp,
        "fn": fn,
        "n_pred": tp + fp,
        "n_truth": tp + fn,
        "precision": _ratio(tp, tp + fp),
        "recall": _ratio(tp, tp + fn),
        "f1": _ratio(2 * tp, 2 * tp + fp + fn),
        "label_accuracy": _ratio(int(label_ok.fillna(False).astype(bool).sum()), tp),
        **stats,
        **inventory_summary(matches),
    }


def class_of(matches: pd.DataFrame) -> pd.Series:
    """The class each row counts under: the truth label for TP and FN, the predicted for FP."""
    return matches["truth_label"].where(matches["outcome"] != FP, matches["pred_label"])


def compute_metrics(matches: pd.DataFrame) -> dict:
    """Overall summary plus ``per_class`` and ``per_segment`` summaries (sorted keys)."""
    out = summarize(matches)
    out["label_confusion"] = label_confusion(matches)
    classes = class_of(matches).astype(str)
    out["per_class"] = {str(c): summarize(matches[classes == c]) for c in sorted(set(classes))}
    segments = matches["segment"].astype(str)
    out["per_segment"] = {str(s): summarize(matches[segments == s]) for s in sorted(set(segments))}
    return out


def _rounded(value, key: str = ""):
    if isinstance(value, dict):
        return {k: _rounded(v, k) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v, key) for v in value]
    if isinstance(value, float):
        if key in RATIO_KEYS:
            return round(value, 6)
        if key.endswith("_m"):
            return round(value, 4)  # 0.1 mm: far below any GPS error
        if key.endswith("_deg"):
            return round(value, 3)
    return value


def metrics_json(metrics: dict) -> str:
    """``metrics`` as JSON: sorted keys, ratios to 6 decimals, metres to 0.1 mm, None as null."""
    return json.dumps(_rounded(metrics), indent=2, sort_keys=True, allow_nan=False) + "\n"
