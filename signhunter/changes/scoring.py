"""Scoring a ``changes`` table against the truth of a synthetic world (``synth --years``).

Each year's predicted signs (the old and the new signs of the changes table: every sign of
both surveys is in it once) are matched one-to-one to that year's present, annotated truth
signs within ``radius_m``, road by road, exactly as ``evaluate`` matches a survey
(:func:`signhunter.evaluate.matching.match_signs`, class-agnostic). A truth sign stands for its
physical sign (road, post_id, slot: :mod:`signhunter.changes.truth`), so a predicted change
names the physical sign(s) it is about:

* a pair (unchanged, moved, replaced) is **right** when its old and its new sign matched the
  same physical sign and that sign's true change is the predicted one; a pair of two physical
  signs, or with a sign that matched nothing, is **wrong**;
* ``removed`` is right when its old sign matched a physical sign that was removed, ``added``
  when its new sign matched one that was added; a sign that matched nothing is wrong;
* (the matching prefers a truth sign of the prediction's own label by :data:`LABEL_TIE_M`, so
  the signs of one post, at one position, are told apart by their labels; two signs of one post
  with the same labels in both years are interchangeable: a pair of them names either)
* an ``unsurveyed`` sign (the other survey never had it in view) or an ``unconfirmed`` one (the
  other survey detected it but did not map it) makes no claim and is not scored (counted in
  ``unsurveyed``, ``unconfirmed``);
* a prediction about a sign the other survey could not have seen (present in both years but
  boxed in no frame of one of them) is **ignored**, neither right nor wrong.

Per change type: ``precision = right / (predicted - ignored)`` (``precision_strict = right /
predicted``, the ignored counted as wrong), ``recall = found / truth``
where ``truth`` counts the observable true changes of the type and ``found`` those a right
prediction names; a ratio over zero is ``None``. ``confusion[true][predicted]`` says what became
of each observable true change (``missed``: no prediction names it; ``split``: its old sign
was called removed and its new sign added; ``mispaired``: a pair names it with another sign).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.assignment import assign
from signhunter.changes.config import CHANGE_TYPES, NO_CLAIM, PAIRED, UNCONFIRMED, UNSURVEYED
from signhunter.changes.truth import KEY, true_changes, year_truth
from signhunter.evaluate.matching import distance_matrix, match_signs
from signhunter.evaluate.metrics import summarize

OUTCOMES = ("missed", "split", "mispaired")
LABEL_TIE_M = 0.5  # metres added to a match of two labels (the assemblies' tie-break)


def _signs(changes: pd.DataFrame, side: str) -> pd.DataFrame:
    rows = changes[changes[f"{side}_sign_id"].notna()]
    return (
        pd.DataFrame(
            {
                "sign_id": rows[f"{side}_sign_id"].astype(np.int64),
                "segment": rows["segment"].astype(str),
                "label": rows[f"{side}_label"].astype(str),
                "lat": rows[f"{side}_lat"].astype(np.float64),
                "lon": rows[f"{side}_lon"].astype(np.float64),
            }
        )
        .drop_duplicates("sign_id")
        .reset_index(drop=True)
    )


def _keys(changes, side, truth, year, radius_m):
    """(pred sign id -> physical key of its truth match, the year's detection summary).

    The matching is evaluate's (one-to-one within the radius, the most pairs, then the least
    distance) with :data:`LABEL_TIE_M` added to a pair of two labels: the signs of one
    assembly stand at one place, and the label says which of them a prediction is."""
    t = year_truth(truth, year)
    pred = _signs(changes, side)
    found = {}
    for road, p in pred.groupby("segment", sort=True):
        g = t[t["segment"] == road].reset_index(drop=True)
        p = p.reset_index(drop=True)
        dist = distance_matrix(p, g)
        if not dist.size:
            continue
        other = p["label"].to_numpy(object)[:, None] != g["label"].to_numpy(object)[None, :]
        cost = np.where(dist <= radius_m, dist + LABEL_TIE_M * other, np.nan)
        rows, cols = assign(cost, cutoff=np.inf)
        for i, j in zip(rows, cols, strict=True):
            r = g.iloc[j]
            found[int(p["sign_id"].iloc[i])] = (str(r["road"]), int(r["post_id"]), int(r["slot"]))
    detection = summarize(match_signs(pred, t, radius_m))
    return found, {k: detection[k] for k in ("tp", "fp", "fn", "precision", "recall", "f1")}


def _ratio(num: int, den: int) -> float | None:
    return None if den == 0 else num / den


def _rounded(v: float | None) -> float | None:
    return None if v is None else round(v, 6)


def _f1(p: float | None, r: float | None) -> float | None:
    if p is None or r is None:
        return None
    return 0.0 if p + r == 0 else 2 * p * r / (p + r)


def score_changes(
    changes: pd.DataFrame,
    truth: pd.DataFrame,
    old_year: int,
    new_year: int,
    radius_m: float,
    poses: pd.DataFrame | None = None,
    geometry=None,
) -> dict:
    """Precision, recall and F1 per change type, a confusion table, and each year's detection
    figures (module docstring). ``truth``: a ``truth_signs`` table with ``road`` and ``slot``
    (:func:`~signhunter.changes.truth.read_truth_signs`); ``poses`` and ``geometry``
    (:func:`~signhunter.changes.truth.read_truth_poses`, ``ViewGeometry.of_world``): a removal
    or an addition where the other survey's camera never passed is not observable."""
    events = true_changes(truth, old_year, new_year, poses, geometry)
    type_of = {tuple(k): c for *k, c in events[[*KEY, "change"]].itertuples(index=False)}
    labels_of = {
        tuple(k): (a, b)
        for *k, a, b in events[[*KEY, "old_label", "new_label"]].itertuples(index=False)
    }

    def twins(a, b) -> bool:
        """Two signs of one post with the same labels in both years: interchangeable."""
        return a[:2] == b[:2] and labels_of[a] == labels_of[b] and None not in labels_of[a]

    observable = {tuple(k) for *k, ok in events[[*KEY, "observable"]].itertuples(index=False) if ok}
    ko_of, det_old = _keys(changes, "old", truth, old_year, radius_m)
    kn_of, det_new = _keys(changes, "new", truth, new_year, radius_m)
    right = dict.fromkeys(CHANGE_TYPES, 0)
    wrong = dict.fromkeys(CHANGE_TYPES, 0)
    ignored = dict.fromkeys(CHANGE_TYPES, 0)
    found: dict[str, set] = {k: set() for k in CHANGE_TYPES}
    named: dict[tuple, list[str]] = {}  # physical key -> what predictions said of it
    unsurveyed = 0
    unconfirmed = 0
    for rec in changes.itertuples(index=False):
        kind = str(rec.change)
        ko = None if pd.isna(rec.old_sign_id) else ko_of.get(int(rec.old_sign_id))
        kn = None if pd.isna(rec.new_sign_id) else kn_of.get(int(rec.new_sign_id))
        if kind in NO_CLAIM:  # no claim made: not scored
            unsurveyed += kind == UNSURVEYED
            unconfirmed += kind == UNCONFIRMED
            if (ko or kn) is not None:
                named.setdefault(ko or kn, []).append(kind)
            continue
        if kind in PAIRED:
            same = ko is not None and kn is not None and (ko == kn or twins(ko, kn))
            key = ko if same else None
            kn = ko if same else kn
            for k in {ko, kn} - {None}:
                named.setdefault(k, []).append(kind if k == key else "mispaired")
        else:
            key = ko if kind == "removed" else kn
            if key is not None:
                named.setdefault(key, []).append(kind)
        if key is None:
            wrong[kind] += 1
        elif type_of.get(key) == kind:
            right[kind] += 1
            found[kind].add(key)
        elif key not in observable and type_of.get(key) in PAIRED:
            ignored[kind] += 1
        else:
            wrong[kind] += 1
    confusion = {t: dict.fromkeys((*CHANGE_TYPES, *NO_CLAIM, *OUTCOMES), 0) for t in CHANGE_TYPES}
    n_truth = dict.fromkeys(CHANGE_TYPES, 0)
    for key in sorted(observable):
        t = type_of[key]
        n_truth[t] += 1
        said = named.get(key, [])
        paired = [s for s in said if s in PAIRED]
        if paired:
            confusion[t][paired[0]] += 1
        elif "removed" in said and "added" in said:
            confusion[t]["split"] += 1
        elif said:
            confusion[t][said[0]] += 1
        else:
            confusion[t]["missed"] += 1
    per_type = {}
    for t in CHANGE_TYPES:
        tp, fp, n = right[t], wrong[t], n_truth[t]
        got = len(found[t])
        per_type[t] = {
            "predicted": tp + fp + ignored[t],
            "right": tp,
            "wrong": fp,
            "ignored": ignored[t],
            "truth": n,
            "found": got,
            "precision": _ratio(tp, tp + fp),
            # the ignored counted as wrong: what a user of the table sees
            "precision_strict": _rounded(_ratio(tp, tp + fp + ignored[t])),
            "recall": _ratio(got, n),
            "f1": _f1(_ratio(tp, tp + fp), _ratio(got, n)),
        }
    return {
        "old_year": int(old_year),
        "new_year": int(new_year),
        "radius_m": float(radius_m),
        "per_type": per_type,
        "confusion": confusion,
        "unsurveyed": unsurveyed,
        "unconfirmed": unconfirmed,
        "detection": {str(old_year): det_old, str(new_year): det_new},
        "unobservable": {
            t: int(((events["change"] == t) & ~events["observable"]).sum()) for t in CHANGE_TYPES
        },
    }
