"""Two surveys of one road put an unchanged sign closer to the truth than either alone.

Each year's camera GPS has its own error (a bias over a minute, docs/synth.md), and no method
can remove it from one survey (``benchmarks.position_error``). Two surveys are two independent
measurements: ``changes`` gives every unchanged sign ``fused_lat``/``fused_lon``, the
covariance-weighted mean of the two positions. This scores it on a ``synth --years`` world::

    python -m benchmarks.repeat_surveys WORLD RUN_DIR [RUN_DIR ...]

Each ``RUN_DIR`` holds ``<year>/signs.parquet`` and ``<year>/detections.parquet`` (what
``signhunter run WORLD -o RUN_DIR`` writes); the years are paired in order, the signs are
condensed again from ``<year>/tracks.parquet`` when ``--recondense`` is given (so that a change
to condense is measured). Over the unchanged pairs whose two signs are true positives of one
truth sign (15 m), it prints the mean error of the old year, the new year and the fused one.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.changes.coverage import surveys_in
from signhunter.changes.stage import detect_changes
from signhunter.cli.evaluate_cmd import load_truth
from signhunter.evaluate.stage import evaluate
from signhunter.geo import haversine_m


def year_signs(run: Path, year: str, recondense: bool) -> pd.DataFrame:
    if not recondense:
        return pd.read_parquet(run / year / "signs.parquet")
    from signhunter.condense.stage import condense

    return condense(pd.read_parquet(run / year / "tracks.parquet")).table


def truth_of(signs: pd.DataFrame, world: Path, year: str) -> pd.DataFrame:
    """Per predicted sign id of ``signs``: the truth position of its TP partner."""
    annotations, segments, _ = load_truth(world / year)
    m = evaluate(signs, annotations, None, segments).table
    tp = m[m["outcome"] == "TP"]
    return tp.set_index(["segment", "pred_sign_id"])[["truth_sign_id", "truth_lat", "truth_lon"]]


def score_pair(world: Path, run: Path, old: str, new: str, recondense: bool) -> list[dict]:
    s_old, s_new = year_signs(run, old, recondense), year_signs(run, new, recondense)
    changes = detect_changes(s_old, s_new, **surveys_in(run / old, run / new)).table
    t_old, t_new = truth_of(s_old, world, old), truth_of(s_new, world, new)
    rows = []
    for c in changes[changes["change"] == "unchanged"].itertuples(index=False):
        ko, kn = (c.old_segment, int(c.old_sign_id)), (c.new_segment, int(c.new_sign_id))
        if ko not in t_old.index or kn not in t_new.index:
            continue
        a, b = t_old.loc[ko], t_new.loc[kn]
        if a["truth_sign_id"] != b["truth_sign_id"]:
            continue
        lat, lon = b["truth_lat"], b["truth_lon"]
        rows.append(
            {
                "road": c.segment,
                "old_m": float(haversine_m(c.old_lat, c.old_lon, lat, lon)),
                "new_m": float(haversine_m(c.new_lat, c.new_lon, lat, lon)),
                "fused_m": float(haversine_m(c.fused_lat, c.fused_lon, lat, lon)),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("world", type=Path)
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--recondense", action="store_true")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    years = sorted(p.name for p in args.world.iterdir() if p.is_dir() and p.name.isdigit())
    out = {}
    for run in args.runs:
        for old, new in zip(years, years[1:], strict=False):
            rows = pd.DataFrame(score_pair(args.world, run, old, new, args.recondense))
            key = f"{run} {old}->{new}"
            out[key] = {"pairs": len(rows)} | {
                c: float(np.mean(rows[c])) if len(rows) else None
                for c in ("old_m", "new_m", "fused_m")
            }
            print(key, json.dumps(out[key]))
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
