"""Choose the inventory's constants (signhunter/weights/condense/inventory.json) on held-out worlds.

    .venv/bin/python -m benchmarks.inventory_calibration TRACKS TRUTH [TRACKS TRUTH ...] [--write]

Each ``TRACKS TRUTH`` pair is a tracks table (``signhunter track``) of a synthetic world that no
model was trained on and no other default was chosen on (data/val, data/val2), and that world's
folder (its annotations and ``truth/signs.parquet``). The tracks are condensed once with the
defaults; then each inventory constant is varied alone over a small grid and the signs of all
worlds are scored end to end (15 m, :mod:`signhunter.evaluate.inventory`), the figures pooled
over the worlds' true positives:

- ``label_near_px`` (the label vote's nearness scale; 0: no nearness), by TP label accuracy;
- ``facing_model``, by the median facing error;
- ``post_radius_m`` and ``post_min_overlap``, then ``post_range_gap``, by the post grouping
  accuracy;
- ``gps_sigma_m`` (the covariance's floor), by how close the 50 % coverage comes to 0.5 once
  ``ellipse_scale`` is set so that exactly 90 % of the TPs fall in their 90 % ellipse (the 0.9
  quantile of their unscaled d^2 over -2 ln 0.1).

Prints every figure (pooled, and per world for the chosen constants); ``--write`` stores the
chosen constants, with the figures and this command as provenance, in the shipped file.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from signhunter.condense.config import CondenseConfig
from signhunter.condense.inventory import (
    FACING_MODELS,
    INVENTORY_COLUMNS,
    InventoryParams,
    add_inventory,
    default_inventory_path,
    load_inventory,
)
from signhunter.condense.stage import condense
from signhunter.condense.stitch import stitch_tracks
from signhunter.evaluate.inventory import CHI2_2, read_truth_inventory, truth_inventory_file
from signhunter.evaluate.stage import evaluate
from signhunter.io.segments import read_survey
from signhunter.tables import TRACKS, read_table, to_arrow, to_pandas

NEAR_PX = (0.0, 10.0, 20.0, 30.0, 50.0, 80.0, 150.0)
POST_RADII = (1.5, 3.0, 5.0, 8.0, 10.0, 12.0)
POST_OVERLAPS = (0.3, 0.5, 0.7)
POST_RANGE_GAPS = (0.0, 0.25, 0.35, 0.5, 0.75)
GPS_SIGMAS = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


class World:
    """One held-out world: its tracks condensed with the defaults, ready to re-score."""

    def __init__(self, tracks_path: str, truth: str, config: CondenseConfig, params):
        self.name = truth
        tracks = to_pandas(to_arrow(read_table(tracks_path, "tracks"), TRACKS, tracks_path))
        survey = read_survey([Path(truth)])
        self.annotations = survey.annotations
        self.segments = [s.name for s in survey.segments]
        inv_file = truth_inventory_file(truth)
        self.truth_inv = read_truth_inventory(inv_file) if inv_file else None
        self.config = config
        kept = condense(tracks, config, inventory=params).table
        self.stitched, _ = stitch_tracks(tracks, config)
        self.base = kept.drop(columns=[c for c in INVENTORY_COLUMNS if c in kept.columns])
        self.kept = kept

    def evaluate(self, signs):
        return evaluate(
            signs, self.annotations, truth_segments=self.segments, truth_inventory=self.truth_inv
        )

    def score(self, params: InventoryParams):
        return self.evaluate(add_inventory(self.stitched, self.base, params, self.config))


def pooled(results) -> dict:
    """The figures of several worlds' evaluations over all their true positives."""
    tp = np.array([r.summary["tp"] for r in results], np.float64)
    matches = [r.table[r.table["outcome"] == "TP"] for r in results]

    def share(key):
        vals = np.array([r.summary.get(key) for r in results], dtype=object)
        ok = np.array([v is not None for v in vals])
        return float(np.dot(vals[ok].astype(float), tp[ok]) / tp[ok].sum()) if ok.any() else None

    facing = np.concatenate([m["facing_error_deg"].to_numpy(np.float64) for m in matches])
    facing = facing[np.isfinite(facing)]
    d2 = np.concatenate([m["ellipse_d2"].to_numpy(np.float64) for m in matches])
    d2 = d2[np.isfinite(d2)]
    out = {"tp": int(tp.sum()), "d2": d2}
    for key in ("label_accuracy", "side_accuracy", "post_grouping_accuracy"):
        out[key] = share(key)
    out["post_pair_recall"] = share("post_pair_recall")
    out["post_pair_precision"] = share("post_pair_precision")
    out["facing_error_median_deg"] = float(np.median(facing)) if len(facing) else None
    out["ellipse_coverage_50"] = float((d2 <= CHI2_2[50]).mean()) if len(d2) else None
    out["ellipse_coverage_90"] = float((d2 <= CHI2_2[90]).mean()) if len(d2) else None
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("worlds", nargs="+", help="TRACKS TRUTH pairs")
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    if len(args.worlds) % 2:
        ap.error("give TRACKS TRUTH pairs")
    config = CondenseConfig()
    base_params = replace(load_inventory(), ellipse_scale=1.0)
    pairs = list(zip(args.worlds[::2], args.worlds[1::2], strict=True))
    worlds = [World(t, truth, config, base_params) for t, truth in pairs]
    # the label condense had before the inventory vote: the score-weighted mode of the method
    before = pooled(
        [
            w.evaluate(w.kept.assign(label=_method_labels(w.stitched, w.base, config)))
            for w in worlds
        ]
    )

    def score(params: InventoryParams) -> dict:
        return pooled([w.score(params) for w in worlds])

    n_signs = sum(len(w.base) for w in worlds)
    figures: dict = {"signs": n_signs, "label_accuracy_before": before["label_accuracy"]}
    print(
        f"{n_signs} signs in {len(worlds)} world(s); TP label accuracy with the method's label: "
        f"{before['label_accuracy']:.4f} (tp {before['tp']})"
    )
    chosen = base_params
    acc = {h: score(replace(chosen, label_near_px=h))["label_accuracy"] for h in NEAR_PX}
    for h, a in acc.items():
        print(f"label_near_px {h:6.1f}: label accuracy {a:.4f}")
    chosen = replace(chosen, label_near_px=max(NEAR_PX, key=lambda h: (acc[h], -h)))
    figures["label_accuracy"] = acc[chosen.label_near_px]
    fac = {}
    for model in FACING_MODELS:
        fac[model] = score(replace(chosen, facing_model=model))["facing_error_median_deg"]
        print(f"facing_model {model}: median facing error {fac[model]:.2f} deg")
    chosen = replace(chosen, facing_model=min(fac, key=fac.get))
    figures["facing_error_median_deg"] = fac[chosen.facing_model]
    posts = {}
    for r in POST_RADII:
        for o in POST_OVERLAPS:
            s = score(replace(chosen, post_radius_m=r, post_min_overlap=o))
            posts[(r, o)] = s["post_grouping_accuracy"]
            print(
                f"post_radius_m {r:4.1f} overlap {o:.1f}: grouping "
                f"{_f(s['post_grouping_accuracy'])}"
                f" (pairs recall {_f(s['post_pair_recall'])}, precision "
                f"{_f(s['post_pair_precision'])})"
            )
    best = max(posts, key=lambda k: (posts[k], -k[0], k[1]))
    chosen = replace(chosen, post_radius_m=best[0], post_min_overlap=best[1])
    gaps = {}
    for gap in POST_RANGE_GAPS:
        gaps[gap] = score(replace(chosen, post_range_gap=gap))["post_grouping_accuracy"]
        print(f"post_range_gap {gap:.2f}: grouping {_f(gaps[gap])}")
    chosen = replace(chosen, post_range_gap=max(POST_RANGE_GAPS, key=lambda g: (gaps[g], -g)))
    figures["post_grouping_accuracy"] = gaps[chosen.post_range_gap]
    ell = {}
    for g in GPS_SIGMAS:
        d2 = score(replace(chosen, gps_sigma_m=g))["d2"]
        k = float(np.quantile(d2, 0.9) / CHI2_2[90])
        cov50 = float((d2 / k <= CHI2_2[50]).mean())
        ell[g] = (k, cov50)
        print(f"gps_sigma_m {g:.1f}: ellipse_scale {k:.4f}, then 50 % coverage {cov50:.4f}")
    g = min(GPS_SIGMAS, key=lambda g: (abs(ell[g][1] - 0.5), g))
    chosen = replace(chosen, gps_sigma_m=g, ellipse_scale=round(ell[g][0], 4))
    final = score(chosen)
    keys = ("ellipse_coverage_50", "ellipse_coverage_90", "side_accuracy", "label_accuracy")
    figures.update({k: final[k] for k in keys})
    figures["per_world"] = {}
    for w in worlds:
        one = pooled([w.score(chosen)])
        figures["per_world"][w.name] = {k: one[k] for k in (*keys, "post_grouping_accuracy")}
        print(f"{w.name}: " + ", ".join(f"{k} {_f(one[k])}" for k in figures["per_world"][w.name]))
    print("chosen:", json.dumps(asdict(chosen)))
    print("figures:", json.dumps(figures))
    if args.write:
        from signhunter.modelio import read_header, write_header

        path = default_inventory_path()
        provenance = {
            "command": "python -m benchmarks.inventory_calibration " + " ".join(sys.argv[1:]),
            "chosen_on": ", ".join(f"{truth} with {t}" for t, truth in pairs),
            "figures": figures,
        }
        amended = (read_header(path, "inventory").provenance or {}).get("amended")
        if amended:  # benchmarks.road_models' record of side_model / facing_model stays
            provenance["amended"] = amended
        write_header(path, "inventory", {"params": asdict(chosen)}, provenance)
        print(f"wrote {path}")
    return 0


def _method_labels(stitched, signs, config):
    from signhunter.condense.base import Track
    from signhunter.condense.methods import get_condenser

    method = get_condenser(config.method)
    groups = {int(k): g for k, g in stitched.groupby("track_id", sort=False)}
    return [
        method.estimate(
            Track.from_frame(int(s.sign_id), str(s.segment), groups[int(s.sign_id)]), config
        ).label
        for s in signs.itertuples(index=False)
    ]


def _f(v) -> str:
    return "-" if v is None else f"{v:.3f}"


if __name__ == "__main__":
    raise SystemExit(main())
