"""Fit the label confidence (signhunter/weights/condense/label_confidence.json) on held-out worlds.

    .venv/bin/python -m benchmarks.label_calibration TRACKS TRUTH [TRACKS TRUTH ...] [--l2 1]
        [--write]

Each ``TRACKS TRUTH`` pair is a tracks table (``signhunter track``) of a synthetic world no
model was trained on (data/val-val7) and that world's folder. Each world is condensed with the
defaults and scored end to end (15 m); its true positives, labelled right when the voted label
is the truth sign's code, give the cues of :mod:`signhunter.condense.label_confidence`. With
each world held out in turn, a model fitted on the others predicts its signs: printed are the
AUC and the Brier score of that out-of-sample probability and of the vote's share
(``label_score``) beside it, and a reliability table (the mean probability against the share
right, by bin). ``--write`` fits one model on every world's true positives and stores it, with
those figures and this command as provenance, in the shipped file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.condense.label_confidence import (
    LABEL_CUES,
    default_label_confidence_path,
    fit_label_confidence,
    label_cues,
    save_label_confidence,
)
from signhunter.condense.label_fit import label_examples
from signhunter.evaluate.inventory import read_truth_inventory, truth_inventory_file
from signhunter.io.segments import read_survey
from signhunter.tables import TRACKS, read_table, to_arrow, to_pandas

BINS = (0.0, 0.5, 0.7, 0.8, 0.9, 0.95, 1.0)


def true_positives(tracks_path: str, truth: str) -> pd.DataFrame:
    """The true positives of one world condensed with the defaults: the signs' columns with
    ``right`` (the label is the truth's code) and ``world``."""
    tracks = to_pandas(to_arrow(read_table(tracks_path, "tracks"), TRACKS, tracks_path))
    survey = read_survey([Path(truth)])
    inv_file = truth_inventory_file(truth)
    out = label_examples(
        tracks,
        survey.annotations,
        truth_segments=[s.name for s in survey.segments],
        truth_inventory=read_truth_inventory(inv_file) if inv_file else None,
        source=tracks_path,
    )
    return out.assign(world=truth)


def auc(p: np.ndarray, y: np.ndarray) -> float:
    """The probability that a right label outranks a wrong one (ties count half)."""
    from scipy.stats import rankdata

    r = rankdata(p)
    n1 = int(y.sum())
    n0 = len(y) - n1
    return float((r[y].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def held_out(signs: pd.DataFrame, l2: float) -> np.ndarray:
    """Each sign's probability from a model fitted on the other worlds' signs."""
    cues = label_cues(signs)
    y = signs["right"].to_numpy(bool)
    p = np.empty(len(signs))
    for world in pd.unique(signs["world"]):
        out = (signs["world"] == world).to_numpy()
        p[out] = fit_label_confidence(cues[~out], y[~out], l2).predict(cues[out])
    return p


def figures(p: np.ndarray, y: np.ndarray) -> dict:
    return {"auc": round(auc(p, y), 4), "brier": round(float(np.mean((p - y) ** 2)), 4)}


def reliability(p: np.ndarray, y: np.ndarray) -> list[tuple[str, float, float, int]]:
    rows = []
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        inside = (p > lo) & (p <= hi) if lo > 0 else (p <= hi)
        if inside.any():
            rows.append(
                (f"{lo:.2f}-{hi:.2f}", p[inside].mean(), y[inside].mean(), int(inside.sum()))
            )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pairs", nargs="+", help="TRACKS TRUTH [TRACKS TRUTH ...]")
    ap.add_argument("--l2", type=float, default=1.0)
    ap.add_argument("--write", action="store_true", help="store the model in the shipped file")
    args = ap.parse_args(argv)
    if len(args.pairs) % 2:
        ap.error("give TRACKS TRUTH pairs")
    pairs = list(zip(args.pairs[::2], args.pairs[1::2], strict=True))
    if len(pairs) < 2:
        ap.error("give at least two worlds: each is held out in turn and predicted by the rest")
    signs = pd.concat([true_positives(t, w) for t, w in pairs], ignore_index=True)
    y = signs["right"].to_numpy(bool)
    p = held_out(signs, args.l2)
    share = signs["label_score"].to_numpy(np.float64)
    result = {
        "true_positives": len(y),
        "right": int(y.sum()),
        "held_out_by_world": figures(p, y),
        "label_score": figures(share, y),
    }
    print(f"{len(y)} true positives of {len(pairs)} world(s), {int(y.sum())} labels right")
    print(f"label confidence, each world held out: {result['held_out_by_world']}")
    print(f"the vote's share (label_score):        {result['label_score']}")
    for name, q in (("label confidence (held out)", p), ("label_score", share)):
        print(f"\n| {name} | mean | share right | signs |\n|---|---|---|---|")
        for b, mean, right, n in reliability(q, y):
            print(f"| {b} | {mean:.3f} | {right:.3f} | {n} |")
    if args.write:
        command = "python -m benchmarks.label_calibration " + " ".join(args.pairs)
        model = fit_label_confidence(
            label_cues(signs),
            y,
            args.l2,
            provenance={
                "command": command + (f" --l2 {args.l2}" if args.l2 != 1.0 else "") + " --write",
                "chosen_on": ", ".join(w for _, w in pairs),
                "cues": list(LABEL_CUES),
                "figures": result,
            },
        )
        path = save_label_confidence(model, default_label_confidence_path())
        print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
