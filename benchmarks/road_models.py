"""Choose how a sign's side and facing are read (``side_model``, ``facing_model`` of
signhunter/weights/condense/inventory.json) on held-out worlds.

    .venv/bin/python -m benchmarks.road_models TRACKS TRUTH [TRACKS TRUTH ...] [--write]

Each ``TRACKS TRUTH`` pair is a tracks table of a synthetic world no model was trained on and
its folder (data/val, data/val2, data/val3). The tracks are condensed with the defaults and
every pair of models (:data:`~signhunter.condense.inventory.SIDE_MODELS` x
:data:`~signhunter.condense.inventory.FACING_MODELS`) is scored end to end (15 m): the side
accuracy and the median and 90th-percentile facing error of the true positives, per world and
pooled. The chosen pair is the best pooled side accuracy, then the least pooled median facing
error. ``--write`` stores it in the shipped file, with the figures and this command in its
provenance (``amended``: the other constants keep theirs).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from signhunter.condense.inventory import (
    FACING_MODELS,
    SIDE_MODELS,
    default_inventory_path,
    load_inventory,
)

WORLD_KEYS = ("side_accuracy", "facing_error_median_deg")


def score_models(worlds, params) -> dict:
    """``{(side_model, facing_model): {world: (n_tp, n_side_right, facing errors)}}``."""
    from signhunter.condense.stage import condense
    from signhunter.evaluate.stage import evaluate

    out = {}
    for side in SIDE_MODELS:
        for facing in FACING_MODELS:
            chosen = replace(params, side_model=side, facing_model=facing)
            per = {}
            for name, (tracks, ann, segments, inventory) in worlds.items():
                signs = condense(tracks, inventory=chosen).table
                table = evaluate(signs, ann, None, segments, truth_inventory=inventory).table
                tp = table[table["outcome"] == "TP"]
                right = int((tp["pred_side"] == tp["truth_side"]).sum())
                errors = tp["facing_error_deg"].to_numpy(np.float64)
                per[name] = (len(tp), right, errors[np.isfinite(errors)])
            out[(side, facing)] = per
    return out


def pooled(per: dict) -> tuple[float, float, float]:
    """``(side accuracy, median facing error, p90 facing error)`` over every world."""
    n = sum(v[0] for v in per.values())
    right = sum(v[1] for v in per.values())
    errors = np.concatenate([np.zeros(0), *(v[2] for v in per.values())])
    if not n or not len(errors):
        return float("nan"), float("nan"), float("nan")
    return right / n, float(np.median(errors)), float(np.percentile(errors, 90))


def main(argv: list[str] | None = None) -> int:
    from signhunter.cli.evaluate_cmd import load_truth
    from signhunter.evaluate.inventory import truth_inventory_of
    from signhunter.tables import read_table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pairs", nargs="+", help="TRACKS TRUTH [TRACKS TRUTH ...]")
    ap.add_argument("--write", action="store_true", help="amend the shipped inventory file")
    args = ap.parse_args(argv)
    if len(args.pairs) % 2:
        ap.error("give TRACKS TRUTH pairs")
    pairs = list(zip(args.pairs[::2], args.pairs[1::2], strict=True))
    worlds = {}
    for tracks, truth in pairs:
        ann, segments, _ = load_truth(Path(truth))
        inventory = truth_inventory_of([Path(truth)])
        worlds[truth] = (read_table(tracks, "tracks"), ann, segments, inventory)
    params = load_inventory()
    scores = score_models(worlds, params)
    figures = {}
    for (side, facing), per in scores.items():
        acc, med, p90 = pooled(per)
        figures[f"{side}/{facing}"] = {
            "side_accuracy": acc,
            "facing_error_median_deg": med,
            "facing_error_p90_deg": p90,
            "per_world": {
                w: dict(zip(WORLD_KEYS, pooled({w: v})[:2], strict=True)) for w, v in per.items()
            },
        }
        worlds_txt = ", ".join(
            "{} {:.3f} / {:.2f}".format(w, *pooled({w: v})[:2]) for w, v in per.items()
        )
        print(
            f"side {side:7s} facing {facing:7s}: side {acc:.3f}, facing median {med:.2f} "
            f"p90 {p90:.2f} deg ({worlds_txt})"
        )

    def rank(key):
        acc, median, _ = pooled(scores[key])
        return (np.nan_to_num(round(acc, 6), nan=-1.0), -np.nan_to_num(median, nan=np.inf))

    best = max(scores, key=rank)
    print(f"chosen: side_model {best[0]}, facing_model {best[1]}")
    if args.write:
        from signhunter.modelio import read_header, write_header

        path = default_inventory_path()
        header = read_header(path, "inventory")
        doc = dict(header.section("params"))
        doc.update(side_model=best[0], facing_model=best[1])
        provenance = dict(header.provenance or {})
        provenance["amended"] = {
            "params": {"side_model": best[0], "facing_model": best[1]},
            "command": "python -m benchmarks.road_models " + " ".join(sys.argv[1:]),
            "chosen_on": ", ".join(f"{truth} with {t}" for t, truth in pairs),
            "figures": figures,
        }
        write_header(path, "inventory", {"params": doc}, provenance)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
