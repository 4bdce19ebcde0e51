"""The sign filters, cross-validated by segment: the learned confidence against the count rule.

    .venv/bin/python -m benchmarks.sign_filters TRACKS:TRUTH[,TRUTH...] [TRACKS:TRUTH ...]
        [--folds 6 | --by-world]
        [--features log_detections,mean_score,...] [--l2 1.0] [--seed 0]
        [--model logistic|boosted]

Each ``TRACKS`` is a tracks table (``signhunter track``) of annotated segments that no model
was trained on and ``TRUTH`` the folder(s) holding those segments (comma-separated). The
segments of all tables are pooled and dealt into ``--folds`` folds (seeded), or with
``--by-world`` each ``TRACKS:TRUTH`` pair is one fold (every world held out in turn); for each fold
the confidence model is fitted (``condense.confidence_fit``) on the signs of the other folds
and each segment of the fold is condensed and scored end to end (weighted, 15 m, the
evaluation's own matching): with every sign kept (the paper), the count rule
(``CondenseConfig``'s defaults), and the confidence at the fitted model's own threshold and at
fixed cuts. Prints the pooled TP / FP / FN and F1, and the F1 of each world at the model's
threshold.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.condense.confidence import FEATURES, MODEL_TYPES, fit_confidence
from signhunter.condense.confidence_fit import labelled_signs
from signhunter.condense.config import CondenseConfig
from signhunter.condense.stage import condense
from signhunter.evaluate.config import EvaluateConfig
from signhunter.evaluate.stage import evaluate
from signhunter.io.segments import read_survey
from signhunter.tables import read_table

CUTS = (0.4, 0.5, 0.6)


def segments_of(pairs: list[str]) -> list[tuple[str, pd.DataFrame, pd.DataFrame]]:
    """``[(segment, its tracks, its annotations, the pair's index)]`` over every
    ``TRACKS:TRUTH`` pair."""
    out = []
    for world, pair in enumerate(pairs):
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
                    world,
                )
            )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pairs", nargs="+", help="TRACKS:TRUTH")
    ap.add_argument("--folds", type=int, default=6)
    ap.add_argument("--by-world", action="store_true", help="one fold per TRACKS:TRUTH pair")
    ap.add_argument("--features", default=",".join(FEATURES))
    ap.add_argument("--l2", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--model", choices=MODEL_TYPES, default=MODEL_TYPES[0])
    args = ap.parse_args()
    names = args.features.split(",")
    items = segments_of(args.pairs)
    base = CondenseConfig()
    labelled = [labelled_signs(t, a, base) for _, t, a, _ in items]
    folds = folds_of([it[3] for it in items], args.folds, args.by_world, args.seed)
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
    per_world = np.zeros((len(args.pairs), 3), dtype=int)  # at the model's threshold
    thresholds = []
    for test in folds:
        train = [i for i in range(len(items)) if i not in set(test)]
        model = fit_confidence(
            pd.concat([labelled[i].features for i in train], ignore_index=True),
            np.concatenate([labelled[i].is_true for i in train]),
            sum(labelled[i].n_truth for i in train),
            l2=args.l2,
            names=names,
            model_type=args.model,
        )
        thresholds.append(model.threshold)
        for i in test:
            seg, tracks, ann, world = items[i]
            for name, (cfg, _) in filters.items():
                signs = condense(tracks, cfg, confidence=model).table
                m = evaluate(signs, ann, EvaluateConfig(), [seg.rsplit("/", 1)[1]]).summary
                totals[name] += (m["tp"], m["fp"], m["fn"])
                if name == "confidence (model's threshold)":
                    per_world[world] += (m["tp"], m["fp"], m["fn"])
    print(
        f"{len(items)} segments, {sum(s.n_truth for s in labelled)} truth signs, "
        f"{len(folds)} folds{' (one per world)' if args.by_world else ''}; {args.model} model; "
        "features: "
        f"{', '.join(names)}; fitted thresholds " + ", ".join(f"{t:.2f}" for t in thresholds)
    )
    print("\n| sign filter | F1 | TP | FP | FN |\n|---|---|---|---|---|")
    for name, (tp, fp, fn) in totals.items():
        print(f"| {name} | {f1(tp, fp, fn):.3f} | {tp} | {fp} | {fn} |")
    print("\n| world (model's threshold) | F1 | TP | FP | FN |\n|---|---|---|---|---|")
    for pair, (tp, fp, fn) in zip(args.pairs, per_world, strict=True):
        print(f"| {pair.partition(':')[2]} | {f1(tp, fp, fn):.3f} | {tp} | {fp} | {fn} |")


def folds_of(worlds: list[int], n_folds: int, by_world: bool, seed: int) -> list[np.ndarray]:
    """The folds over segments (``worlds[i]``: segment i's world): one per world in order, or
    ``n_folds`` dealt from a seeded permutation (fold k: every ``n_folds``-th of it from k)."""
    if by_world:
        w = np.asarray(worlds)
        return [np.flatnonzero(w == k) for k in sorted(set(worlds))]
    order = np.random.default_rng(seed).permutation(len(worlds))
    return [order[k::n_folds] for k in range(n_folds)]


def f1(tp: int, fp: int, fn: int) -> float:
    """``2 TP / (2 TP + FP + FN)``, 0 with nothing to count."""
    return 2 * tp / max(2 * tp + fp + fn, 1)


if __name__ == "__main__":
    main()
