"""Choose the inventory's constants (signhunter/weights/condense/inventory.json) on held-out worlds.

    .venv/bin/python -m benchmarks.inventory_calibration TRACKS TRUTH [TRACKS TRUTH ...] [--write]

Each ``TRACKS TRUTH`` pair is a tracks table (``signhunter track``) of a synthetic world that no
model was trained on and no other default was chosen on (data/val-val7), and that world's
folder (its annotations and ``truth/``: ``signs.parquet``, ``annotations.parquet``,
``poses.parquet``). The tracks are condensed once with the defaults but no posts (each sign but
coincident ones keeps its own position); then each inventory constant is varied over a small
grid, the posts grouped and their positions shared anew, and the signs of all worlds scored
end to end (15 m, :mod:`signhunter.evaluate.inventory`), the figures pooled over the worlds'
true positives:

- ``label_near_px`` (the label vote's nearness scale; 0: no nearness), by TP label accuracy;
- ``facing_model``, by the median facing error;
- ``post_radius_m``, ``post_min_overlap`` and ``post_max_against`` together, then
  ``post_range_gap``, then ``post_max_drift``, then ``post_min_shared`` (each: ties to off,
  then to the limit that refuses the fewest joins), then ``post_radius_unakin_m`` with
  ``post_min_together_unakin`` (the stricter join of two signs whose labels are not akin;
  ties to the pair that refuses the fewest joins), by the post grouping accuracy;
- ``gps_sigma_m`` and ``ellipse_scale`` (the covariance is ``k (own + g^2 I)``): the GPS share
  ``k g^2`` is held at the camera's own GPS error on the worlds (the mean square, per axis, of
  the recorded-minus-true camera offset averaged over the frames that boxed each truth sign,
  ``benchmarks.position_error``); ``k`` is the one that puts a target share of the pooled TPs
  in their 90 % ellipse, the target (0.88-0.95) the one that puts the most worlds inside the
  issue's band of 0.85-0.95 (ties: the target nearest 0.9, then the lower), each world's
  coverage measured anew at each target's constants (a post's shared position leans on its
  members' covariances, so the d^2 of a post's signs does not scale as ``1 / k``). A world's GPS
  bias is shared by all of its signs, so one world's coverage strays far from the pooled one,
  most often below it: the band is met world by world, not in the pool.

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
import pandas as pd

from benchmarks.position_error import sign_gps_offsets
from signhunter.condense.config import CondenseConfig
from signhunter.condense.inventory import (
    FACING_MODELS,
    INVENTORY_COLUMNS,
    InventoryParams,
    add_inventory,
    default_inventory_path,
    load_inventory,
)
from signhunter.condense.label_confidence import load_label_confidence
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
POST_AGAINST = (1.0, 0.67, 0.5, 0.34, 0.0)
POST_DRIFTS = (0.0, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)
POST_SHARED = (0.0, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0)
POST_RADII_UNAKIN = (0.0, 3.0, 4.0, 5.0, 6.0, 8.0)
POST_TOGETHER_UNAKIN = (0.5, 0.75, 1.0)
GPS_SIGMAS = tuple(np.arange(2.0, 8.01, 0.25).round(2).tolist())
ELLIPSE_TARGETS = (0.88, 0.89, 0.9, 0.91, 0.92, 0.93, 0.94, 0.95)
ELLIPSE_BAND = (0.85, 0.95)  # issue 13: a world's 90 % ellipse coverage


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
        self.label_model = load_label_confidence()  # once, not at every grid point
        # no posts: each sign keeps its own position, for score() to group and share anew
        alone = replace(params, post_radius_m=0.0)
        kept = condense(tracks, config, inventory=alone).table
        self.stitched, _ = stitch_tracks(tracks, config)
        self.base = kept.drop(columns=[c for c in INVENTORY_COLUMNS if c in kept.columns])
        self.kept = kept
        folder = Path(truth) / "truth"  # the camera's true poses: its GPS error per sign
        self.gps = sign_gps_offsets(
            pd.read_parquet(folder / "annotations.parquet"),
            pd.read_parquet(folder / "poses.parquet"),
        )

    def evaluate(self, signs):
        return evaluate(
            signs, self.annotations, truth_segments=self.segments, truth_inventory=self.truth_inv
        )

    def score(self, params: InventoryParams):
        signs = add_inventory(self.stitched, self.base, params, self.config, self.label_model)
        return self.evaluate(signs)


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
            for a in POST_AGAINST:
                s = score(replace(chosen, post_radius_m=r, post_min_overlap=o, post_max_against=a))
                posts[(r, o, a)] = s["post_grouping_accuracy"]
                print(
                    f"post_radius_m {r:4.1f} overlap {o:.1f} against {a:.2f}: grouping "
                    f"{_f(s['post_grouping_accuracy'])}"
                    f" (pairs recall {_f(s['post_pair_recall'])}, precision "
                    f"{_f(s['post_pair_precision'])})"
                )
    best = max(posts, key=lambda k: (posts[k], -k[0], k[1], k[2]))
    chosen = replace(
        chosen, post_radius_m=best[0], post_min_overlap=best[1], post_max_against=best[2]
    )
    # the optional checks, one after another, each at the best of its grid
    for name, grid, least in (
        ("post_range_gap", POST_RANGE_GAPS, False),
        ("post_max_drift", POST_DRIFTS, False),
        ("post_min_shared", POST_SHARED, True),
    ):
        cuts = {}
        for c in grid:
            cuts[c] = score(replace(chosen, **{name: c}))["post_grouping_accuracy"]
            print(f"{name} {c:.2f}: grouping {_f(cuts[c])}")
        chosen = replace(chosen, **{name: best_cut(cuts, least=least)})
        figures["post_grouping_accuracy"] = cuts[getattr(chosen, name)]
    unakin = {}
    for r in POST_RADII_UNAKIN:
        for t in POST_TOGETHER_UNAKIN:
            p = replace(chosen, post_radius_unakin_m=r, post_min_together_unakin=t)
            unakin[(r, t)] = score(p)["post_grouping_accuracy"]
            print(f"post_radius_unakin_m {r:4.1f} together {t:.2f}: grouping {_f(unakin[r, t])}")
    r, t = best_unakin(unakin)
    chosen = replace(chosen, post_radius_unakin_m=r, post_min_together_unakin=t)
    figures["post_grouping_accuracy"] = unakin[r, t]
    chosen = replace(chosen, **_ellipse(worlds, chosen, figures))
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


def best_cut(scores: dict[float, float | None], least: bool = False) -> float:
    """The limit of a check (0: off) with the best score; ties to off, then to the widest
    limit, the one that refuses the fewest joins: the highest of a most (``least`` False), the
    lowest of a least. A missing score (None) ranks last."""
    sign = -1 if least else 1
    return max(scores, key=lambda c: (scores[c] is not None, scores[c] or 0.0, c == 0, sign * c))


def best_unakin(scores: dict[tuple[float, float], float | None]) -> tuple[float, float]:
    """The ``(post_radius_unakin_m, post_min_together_unakin)`` of the best score; ties to the
    pair that refuses the fewest joins: no radius (0), then the widest, then the lowest share.
    A missing score (None) ranks last."""
    return max(
        scores,
        key=lambda k: (scores[k] is not None, scores[k] or 0.0, k[0] == 0, k[0], -k[1]),
    )


def gps_share(offsets: pd.DataFrame) -> float:
    """The camera's GPS error per axis (m^2): the mean of ``(gps_e^2 + gps_n^2) / 2``."""
    return float(((offsets["gps_e"] ** 2 + offsets["gps_n"] ** 2) / 2).mean())


def choose_ellipse(
    d2: dict[float, list[np.ndarray]],
    share: float,
    targets=ELLIPSE_TARGETS,
    band=ELLIPSE_BAND,
    rescore=None,
) -> tuple[dict, list[dict]]:
    """``(chosen, rows)``: per target share of the pooled TPs inside the 90 % ellipse, the
    ``g`` (a key of ``d2``: each world's unscaled d^2 at that GPS sigma) whose ``k g^2`` comes
    nearest ``share``, its scale ``k``, the worlds' coverage and how many lie inside ``band``;
    ``chosen`` the row with the most inside, ties to the target nearest 0.9, then the lower.

    The coverage is ``d2 / k``'s, or ``rescore(g, k)``'s (each world's coverage measured with
    those constants) where given: a post's shared position is weighted by its members'
    covariances, so its d^2 is not quite the unscaled one over ``k``."""
    rows = []
    for target in targets:
        scales = {g: float(np.quantile(np.concatenate(d2[g]), target) / CHI2_2[90]) for g in d2}
        g = min(scales, key=lambda g: (abs(scales[g] * g * g - share), g))
        k = scales[g]
        if rescore is None:
            cover = [float((x / k <= CHI2_2[90]).mean()) for x in d2[g]]
        else:
            cover = [float(c) for c in rescore(g, k)]
        inside = sum(band[0] <= c <= band[1] for c in cover)
        rows.append({"target": target, "g": g, "k": k, "coverage": cover, "inside": inside})
    chosen = max(rows, key=lambda r: (r["inside"], -abs(r["target"] - 0.9), -r["target"]))
    return chosen, rows


def _ellipse(worlds, chosen: InventoryParams, figures: dict) -> dict:
    """``gps_sigma_m`` and ``ellipse_scale`` (module docstring, :func:`choose_ellipse`)."""
    offsets = pd.concat([w.gps for w in worlds])
    share = gps_share(offsets)
    print(f"camera GPS error of the boxed signs: {share:.3f} m^2 per axis ({len(offsets)} signs)")
    d2 = {}
    for g in GPS_SIGMAS:
        per = [pooled([w.score(replace(chosen, gps_sigma_m=g, ellipse_scale=1.0))]) for w in worlds]
        d2[g] = [r["d2"] for r in per]

    def rescore(g: float, k: float) -> list[float]:
        p = replace(chosen, gps_sigma_m=g, ellipse_scale=round(k, 4))
        return [pooled([w.score(p)])["ellipse_coverage_90"] for w in worlds]

    best, rows = choose_ellipse(d2, share, rescore=rescore)
    for r in rows:
        print(
            f"target {r['target']:.2f}: gps_sigma_m {r['g']:.2f}, ellipse_scale {r['k']:.4f} "
            f"(GPS share {r['k'] * r['g'] ** 2:.2f} m^2), 90 % coverage per world "
            + " ".join(f"{c:.3f}" for c in r["coverage"])
            + f": {r['inside']} inside {ELLIPSE_BAND}"
        )
    figures["gps_share_m2"] = share
    figures["ellipse_target"] = best["target"]
    return {"gps_sigma_m": best["g"], "ellipse_scale": round(best["k"], 4)}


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
