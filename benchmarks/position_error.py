"""Where a mapped sign's metres come from: the camera's GPS error or the estimate itself.

A synthetic world records both the camera's true pose and the pose its GPS reported
(``truth/poses.parquet``). For every true positive of ``evaluate``, the recorded-minus-true
camera offset averaged over the frames of its track's span (``first_frame`` to ``last_frame``,
gaps included) is the part of its error that no condensing method can remove from one survey
(every ray of the track starts that far off); what is left is the estimate's own error::

    error = (pred - truth - gps) + gps

    python -m benchmarks.position_error WORLD [SIGNS.parquet EVAL_DIR/matches.parquet]

prints the world's floor (the mean size of the GPS offset over the frames that boxed each truth
sign: no pipeline is involved) and, given a signs table and evaluate's matches, the mean of
``|error|``, ``|gps|`` and ``|error - gps|`` over its true positives; ``--json`` writes the
per-sign rows as well.

Why the floor bounds the mean error: for a sign whose GPS offset is ``g`` and whose own error
``e`` has mean zero, ``E|e + g| >= |E(e + g)| = |g|`` (Jensen), so no estimate of the sign from
that survey's poses has a mean error under the mean ``|g|``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.geo import local_en


def gps_offsets(poses: pd.DataFrame) -> pd.DataFrame:
    """Recorded-minus-true camera position per frame, metres east and north."""
    east, north = local_en(
        poses["true_lat"].to_numpy(),
        poses["true_lon"].to_numpy(),
        poses["camera_lat"].to_numpy(),
        poses["camera_lon"].to_numpy(),
    )
    out = poses[["segment", "year", "frame"]].copy()
    out["gps_e"], out["gps_n"] = east, north
    return out


def split_errors(signs: pd.DataFrame, matches: pd.DataFrame, poses: pd.DataFrame) -> pd.DataFrame:
    """One row per true positive: its error east/north and the mean GPS offset of its frames."""
    offsets = gps_offsets(poses)
    tp = matches[matches["outcome"] == "TP"]
    spans = signs.set_index(["segment", "sign_id"])[["first_frame", "last_frame"]]
    rows = []
    for m in tp.itertuples(index=False):
        first, last = spans.loc[(m.segment, int(m.pred_sign_id))]
        road = m.segment.rsplit("/", 1)[-1]
        sel = offsets[(offsets["segment"] == road) & offsets["frame"].between(first, last)]
        if "/" in m.segment:
            sel = sel[sel["year"].astype(str) == m.segment.split("/", 1)[0]]
        e, n = local_en(m.truth_lat, m.truth_lon, m.pred_lat, m.pred_lon)
        rows.append(
            {
                "segment": m.segment,
                "pred_sign_id": int(m.pred_sign_id),
                "truth_sign_id": m.truth_sign_id,
                "err_e": float(e),
                "err_n": float(n),
                "gps_e": float(sel["gps_e"].mean()),
                "gps_n": float(sel["gps_n"].mean()),
            }
        )
    return pd.DataFrame(rows)


def sign_gps_offsets(annotations: pd.DataFrame, poses: pd.DataFrame) -> pd.DataFrame:
    """Per boxed truth sign (segment, year, sign_id), the camera's GPS offset (``gps_e``,
    ``gps_n``, metres) averaged over the frames that boxed it: no pipeline involved."""
    offsets = gps_offsets(poses)
    boxed = annotations[["segment", "year", "frame", "sign_id"]].drop_duplicates()
    joined = boxed.merge(offsets, on=["segment", "year", "frame"], how="inner")
    return joined.groupby(["segment", "year", "sign_id"])[["gps_e", "gps_n"]].mean()


def world_floor(annotations: pd.DataFrame, poses: pd.DataFrame) -> dict:
    """The world's own floor, whatever the pipeline: per boxed truth sign, the camera's GPS
    offset averaged over the frames that boxed it; the mean of its size over the signs."""
    per_sign = sign_gps_offsets(annotations, poses)
    size = np.hypot(per_sign["gps_e"], per_sign["gps_n"])
    return {"boxed_signs": int(len(per_sign)), "mean_gps_offset_m": float(size.mean())}


def summary(rows: pd.DataFrame) -> dict:
    total = np.hypot(rows["err_e"], rows["err_n"])
    gps = np.hypot(rows["gps_e"], rows["gps_n"])
    own = np.hypot(rows["err_e"] - rows["gps_e"], rows["err_n"] - rows["gps_n"])
    return {
        "true_positives": int(len(rows)),
        "mean_error_m": float(total.mean()),
        "mean_gps_offset_m": float(gps.mean()),
        "mean_own_error_m": float(own.mean()),
        "median_own_error_m": float(np.median(own)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("world", type=Path)
    parser.add_argument("signs", type=Path, nargs="?", default=None)
    parser.add_argument("matches", type=Path, nargs="?", default=None)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    poses = pd.read_parquet(args.world / "truth" / "poses.parquet")
    annotations = pd.read_parquet(args.world / "truth" / "annotations.parquet")
    out = {"world": world_floor(annotations, poses)}
    rows = pd.DataFrame()
    if args.signs is not None and args.matches is not None:
        rows = split_errors(pd.read_parquet(args.signs), pd.read_parquet(args.matches), poses)
        out["true_positives"] = summary(rows)
    print(json.dumps(out, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps({"summary": out, "rows": rows.to_dict("records")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
