"""The sign filters, cross-validated by segment: the learned confidence against the count rule.

    .venv/bin/python -m benchmarks.sign_filters TRACKS:TRUTH[,TRUTH...] [TRACKS:TRUTH ...]
        [--folds 6]
        [--features log_detections,mean_score,...] [--l2 1.0] [--seed 0]

Each ``TRACKS`` is a tracks table (``signhunter track``) of annotated segments that no model
was trained on and ``TRUTH`` the folder(s) holding those segments (comma-separated). The
segments of all tables are pooled and dealt into ``--folds`` folds (seeded); for each fold
the confidence model is fitted (``condense.confidence_fit``) on the signs of the other folds
and each segment of the fold is condensed and scored end to end (weighted, 15 m, the
evaluation's own matching): with every sign kept (the paper), the count rule
(``CondenseConfig``'s defaults), and the confidence at the fitted model's own threshold and at
fixed cuts. Prints the pooled TP / FP / FN and F1.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.condense.confidence import FEATURES, fit_confidence
from signhunter.condense.confidence_fit import labelled_signs
from signhunter.condense.config import CondenseConfig
from signhunter.condense.stage import condense
from signhunter.evaluate.config import EvaluateConfig
from signhunter.evaluate.stage import evaluate
from signhunter.io.segments import read_survey
from signhunter.tables import read_table

CUTS = (0.4, 0.5, 0.6)


def segments_of(pairs: list[str]) -> list[tuple[str, pd.DataFrame, pd.DataFrame]]:
    """``[(segment, its tracks, its annotations)]`` over every ``TRACKS:TRUTH`` pair."""
    out = []
    for pair in pairs:
        tracks_path, _, truth_path = pair.partition(":")
        if not truth_path:
            raise SystemExit(f"{pair}: expected TRACKS:TRUTH")
        tracks = read_table(Path(tracks_path), "tracks")
        ann = read_survey([Path(p) for p in truth_path.split(",")]).annotations
        for seg in sorted(map(str, ann["segment"].unique())):
            out.append(
                (
                    f"{tracks_path}/{seg}",
                    tracks[tracks["segment"].astype(str) == seg],
                    ann[ann["segment"].astype(str) == seg],
                )
            )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pairs", nargs="+", help="TRACKS:TRUTH")
    ap.add_argument("--folds", type=int, default=6)
    ap.add_argument("--features", default=",".join(FEATURES))
    ap.add_argument("--l2", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    names = args.features.split(",")
    items = segments_of(args.pairs)
    base = CondenseConfig()
    labelled = [labelled_signs(t, a, base) for _, t, a in items]
    order = np.random.default_rng(args.seed).permutation(len(items))
    folds = [order[k :: args.folds] for k in range(args.folds)]
    filters = {
        "none (the paper)": (replace(base, sign_filter="none"), False),
        f"count ({base.min_detections} / {base.single_min_score:g})": (
            replace(base, sign_filter="count"),
            False,
        ),
        "confidence (model's threshold)": (replace(base, sign_filter="confidence"), True),
        **{
            f"confidence ({cut:g})": (
                replace(base, sign_filter="confidence", min_confidence=cut),
                True,
            )
            for cut in CUTS
        },
    }
    totals = {name: np.zeros(3, dtype=int) for name in filters}
    thresholds = []
    for test in folds:
        train = [i for i in range(len(items)) if i not in set(test)]
        model = fit_confidence(
            pd.concat([labelled[i].features for i in train], ignore_index=True),
            np.concatenate([labelled[i].is_true for i in train]),
            sum(labelled[i].n_truth for i in train),
            l2=args.l2,
            names=names,
        )
        thresholds.append(model.threshold)
        for i in test:
            seg, tracks, ann = items[i]
            for name, (cfg, _) in filters.items():
                signs = condense(tracks, cfg, confidence=model).table
                m = evaluate(signs, ann, EvaluateConfig(), [seg.rsplit("/", 1)[1]]).summary
                totals[name] += (m["tp"], m["fp"], m["fn"])
    print(
        f"{len(items)} segments, {sum(s.n_truth for s in labelled)} truth signs, "
        f"{args.folds} folds; features: {', '.join(names)}; fitted thresholds "
        + ", ".join(f"{t:.2f}" for t in thresholds)
    )
    print("\n| sign filter | F1 | TP | FP | FN |\n|---|---|---|---|---|")
    for name, (tp, fp, fn) in totals.items():
        print(f"| {name} | {2 * tp / max(2 * tp + fp + fn, 1):.3f} | {tp} | {fp} | {fn} |")


if __name__ == "__main__":
    main()
