"""Scoring the inventory fields of the true positives: label, side, facing, ellipse, posts.

Definitions (docs/evaluate.md, "Inventory"), over the TP pairs of a ``matches`` table:

- ``label_confusion``: truth label -> predicted label -> count (overall only).
- ``label_confidence_mean`` / ``label_confidence_brier``: the mean of the TPs' predicted
  ``label_confidence`` (beside ``label_accuracy``, which a calibrated confidence matches) and
  the mean of ``(label_confidence - right)^2``, ``right`` 1 where the label is the truth's
  (TPs with a ``label_confidence``).
- ``side_accuracy``: share of TPs whose predicted ``side`` equals the truth's (TPs whose truth
  side is ``left`` or ``right``).
- ``facing_error_median_deg`` / ``facing_error_p90_deg``: of the angle between the predicted
  ``facing_deg`` and the truth's (0-180 degrees; TPs whose truth has a facing).
- ``ellipse_coverage_50`` / ``ellipse_coverage_90``: share of TPs whose true position lies in
  the predicted position's 50 % / 90 % ellipse: ``d^2 = delta^T cov^-1 delta <= -2 ln(1 - p)``
  (the chi-square quantile of 2 degrees of freedom), ``delta`` the truth minus the prediction
  in metres east/north.
- posts, over the pairs of TPs of one segment: ``post_pair_recall`` is the share of pairs on
  one truth post that share a predicted post, ``post_pair_precision`` the share of pairs on one
  predicted post that share a truth post; ``post_grouping_accuracy`` the share of TPs whose
  predicted post-mates among the TPs are exactly their truth post-mates (a TP alone on both is
  right); ``slot_order_accuracy`` the share of pairs on one post in both whose order (which is
  higher) agrees.

Every ratio is ``None`` where its denominator is zero or the columns are missing (a signs
table without the inventory fields, a truth without posts or facings).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.evaluate.matching import TP
from signhunter.geo import angle_diff_deg, local_en

CHI2_2 = {50: -2.0 * np.log(0.5), 90: -2.0 * np.log(0.1)}  # d^2 quantiles, 2 dof

# added to the matches table beyond matching.EXTRA_COLUMNS
INVENTORY_MATCH_COLUMNS = (
    "pred_label_confidence",
    "pred_side",
    "truth_side",
    "facing_error_deg",
    "ellipse_d2",
    "pred_post_id",
    "truth_post_id",
    "pred_slot",
    "truth_slot",
)
SUMMARY_KEYS = (
    "label_confidence_mean",
    "label_confidence_brier",
    "side_accuracy",
    "facing_error_median_deg",
    "facing_error_p90_deg",
    "ellipse_coverage_50",
    "ellipse_coverage_90",
    "post_pair_recall",
    "post_pair_precision",
    "post_grouping_accuracy",
    "slot_order_accuracy",
)
RATIO_KEYS = tuple(k for k in SUMMARY_KEYS if not k.endswith("_deg"))


def truth_inventory_file(truth: str | Path) -> Path | None:
    """A synthetic world's ``truth/signs.parquet`` for a truth folder (the world's root, or a
    segment folder inside it); None when there is none (ARTS, an annotations table)."""
    truth = Path(truth)
    if not truth.is_dir():
        return None
    for folder in (truth, truth.parent):
        candidate = folder / "truth" / "signs.parquet"
        if candidate.is_file():
            return candidate
    return None


def truth_inventory_of(paths) -> pd.DataFrame | None:
    """The truth inventory of the first of ``paths`` (truth folders or tables) that has one
    (:func:`truth_inventory_file`), or None: what ``evaluate`` and ``run`` both read."""
    for path in paths:
        found = truth_inventory_file(path)
        if found is not None:
            return read_truth_inventory(found)
    return None


def read_truth_inventory(path: str | Path) -> pd.DataFrame:
    """The ``truth_signs`` table at ``path``: one row per (segment, sign_id), the standing ones
    of the last survey year first."""
    from signhunter.tables import read_table

    t = read_table(path, "truth_signs")
    t = t.sort_values(["present", "year"], kind="stable")
    return t.drop_duplicates(["segment", "sign_id"], keep="last").reset_index(drop=True)


def _lookup(matches, key_col, table, key, col, default=np.nan) -> np.ndarray:
    if table is None or col not in table.columns or key not in table.columns:
        return np.full(len(matches), default, dtype=object if default is None else np.float64)
    t = table.drop_duplicates(["segment", key]).copy()
    t["_key"] = t["segment"].astype(str) + "\x00" + t[key].astype(str)
    values = t.set_index("_key")[col]
    keys = matches["segment"].astype(str) + "\x00" + matches[key_col].astype(str)
    out = values.reindex(keys.to_numpy()).to_numpy()
    missing = matches[key_col].isna().to_numpy()
    out = out.astype(object if default is None else np.float64)
    out[missing] = default
    return out


def add_inventory_columns(
    matches: pd.DataFrame,
    pred: pd.DataFrame,
    truth: pd.DataFrame,
    truth_inventory: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """``matches`` with :data:`INVENTORY_MATCH_COLUMNS` (NaN/null where not known).

    ``pred``: the signs table; ``truth``: the truth signs from the annotations (their ``side``);
    ``truth_inventory``: a synthetic world's ``truth_signs`` (``post_id``, ``slot``,
    ``facing_deg``) or None.
    """
    out = matches.copy()
    out["pred_label_confidence"] = _lookup(out, "pred_sign_id", pred, "sign_id", "label_confidence")
    out["pred_side"] = _lookup(out, "pred_sign_id", pred, "sign_id", "side", None)
    truth_side = _lookup(out, "truth_sign_id", truth, "sign_id", "side", None)
    if truth_inventory is not None and "side" in truth_inventory.columns:
        inv_side = _lookup(out, "truth_sign_id", truth_inventory, "sign_id", "side", None)
        known = pd.Series(truth_side).isin(["left", "right"]).to_numpy()
        truth_side = np.where(known, truth_side, inv_side)
    out["truth_side"] = truth_side
    facing_p = _lookup(out, "pred_sign_id", pred, "sign_id", "facing_deg")
    facing_t = _lookup(out, "truth_sign_id", truth_inventory, "sign_id", "facing_deg")
    out["facing_error_deg"] = np.abs(angle_diff_deg(facing_p, facing_t))  # in [0, 180]
    cov = [
        _lookup(out, "pred_sign_id", pred, "sign_id", c)
        for c in ("cov_ee_m2", "cov_en_m2", "cov_nn_m2")
    ]
    out["ellipse_d2"] = _mahalanobis2(out, *cov)
    for side, key_col, table, key in (
        ("pred", "pred_sign_id", pred, "sign_id"),
        ("truth", "truth_sign_id", truth_inventory, "sign_id"),
    ):
        out[f"{side}_post_id"] = _lookup(out, key_col, table, key, "post_id")
        out[f"{side}_slot"] = _lookup(out, key_col, table, key, "slot")
    return out


def _mahalanobis2(m: pd.DataFrame, ee, en, nn) -> np.ndarray:
    ok = m["outcome"].eq(TP).to_numpy() & np.isfinite(ee) & np.isfinite(en) & np.isfinite(nn)
    out = np.full(len(m), np.nan)
    if not ok.any():
        return out
    east, north = local_en(
        m["pred_lat"].to_numpy(np.float64)[ok],
        m["pred_lon"].to_numpy(np.float64)[ok],
        m["truth_lat"].to_numpy(np.float64)[ok],
        m["truth_lon"].to_numpy(np.float64)[ok],
    )
    det = ee[ok] * nn[ok] - en[ok] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        d2 = (nn[ok] * east**2 - 2 * en[ok] * east * north + ee[ok] * north**2) / det
    out[ok] = np.where(det > 0, d2, np.inf)
    return out


def _share(ok: np.ndarray) -> float | None:
    return float(ok.mean()) if len(ok) else None


def _posts(tp: pd.DataFrame) -> dict:
    keys = ("post_pair_recall", "post_pair_precision", "post_grouping_accuracy")
    out: dict = dict.fromkeys((*keys, "slot_order_accuracy"))
    p = tp["pred_post_id"].to_numpy(np.float64)
    t = tp["truth_post_id"].to_numpy(np.float64)
    ok = np.isfinite(p) & np.isfinite(t)
    if not ok.any():
        return out
    tp = tp[ok]
    both = same_t = same_p = 0
    order_ok = order_n = 0
    right = []
    for _, g in tp.groupby(tp["segment"].astype(str), sort=False):
        gp, gt = g["pred_post_id"].to_numpy(), g["truth_post_id"].to_numpy()
        sp, st = gp[:, None] == gp[None, :], gt[:, None] == gt[None, :]
        iu = np.triu_indices(len(g), k=1)
        same_p += int(sp[iu].sum())
        same_t += int(st[iu].sum())
        both += int((sp & st)[iu].sum())
        right += (sp == st).all(axis=1).tolist()
        a, b = iu
        on_both = (sp & st)[iu]
        ps, ts = g["pred_slot"].to_numpy(np.float64), g["truth_slot"].to_numpy(np.float64)
        a, b = a[on_both], b[on_both]
        order_n += len(a)
        order_ok += int((np.sign(ps[a] - ps[b]) == np.sign(ts[a] - ts[b])).sum())
    out["post_pair_recall"] = both / same_t if same_t else None
    out["post_pair_precision"] = both / same_p if same_p else None
    out["post_grouping_accuracy"] = _share(np.asarray(right, dtype=bool))
    out["slot_order_accuracy"] = order_ok / order_n if order_n else None
    return out


def inventory_summary(matches: pd.DataFrame) -> dict:
    """The :data:`SUMMARY_KEYS` of a set of matches rows (None where undefined)."""
    out: dict = dict.fromkeys(SUMMARY_KEYS)
    if not set(INVENTORY_MATCH_COLUMNS) <= set(matches.columns):
        return out
    tp = matches[matches["outcome"] == TP]
    p = tp["pred_label_confidence"].to_numpy(np.float64)
    right = tp["label_match"].to_numpy(object) if "label_match" in tp else np.full(len(tp), None)
    known = np.isfinite(p) & pd.notna(right)
    if known.any():
        y = right[known].astype(bool)
        out["label_confidence_mean"] = float(p[known].mean())
        out["label_confidence_brier"] = float(np.mean((p[known] - y) ** 2))
    sides = tp[tp["truth_side"].isin(["left", "right"]) & tp["pred_side"].notna()]
    out["side_accuracy"] = _share((sides["pred_side"] == sides["truth_side"]).to_numpy())
    err = tp["facing_error_deg"].to_numpy(np.float64)
    err = err[np.isfinite(err)]
    if len(err):
        out["facing_error_median_deg"] = float(np.median(err))
        out["facing_error_p90_deg"] = float(np.percentile(err, 90))
    d2 = tp["ellipse_d2"].to_numpy(np.float64)
    d2 = d2[~np.isnan(d2)]
    for p, q in CHI2_2.items():
        out[f"ellipse_coverage_{p}"] = _share(d2 <= q)
    out.update(_posts(tp))
    return out


def label_confusion(matches: pd.DataFrame) -> dict[str, dict[str, int]]:
    """Truth label -> predicted label -> number of TPs (sorted keys)."""
    tp = matches[matches["outcome"] == TP]
    counts = tp.groupby([tp["truth_label"].astype(str), tp["pred_label"].astype(str)]).size()
    out: dict[str, dict[str, int]] = {}
    for (t, p), n in sorted(counts.items()):
        out.setdefault(t, {})[p] = int(n)
    return out


def top_confusions(confusion: dict[str, dict[str, int]], n: int = 5) -> list[tuple[str, str, int]]:
    """The ``n`` most frequent wrong (truth, predicted, count) pairs, most first."""
    wrong = [(t, p, c) for t, row in confusion.items() for p, c in row.items() if p != t]
    return sorted(wrong, key=lambda x: (-x[2], x[0], x[1]))[:n]
