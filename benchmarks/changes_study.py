"""The truth-derived study of the change detector (docs/changes.md, docs/results.md).

Two synthetic worlds of their own seeds (7000, 7001; 15 segments x 40 frames x 2 years,
geometry only: no pixels, no detector). Each year's predicted signs are its present, boxed
truth signs moved by a per-road survey bias and a per-sign error (metres per axis); the cameras
are the recorded poses. The changes are scored against the truth per change type.

    .venv/bin/python -m benchmarks.changes_study            # a few minutes on one core
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.changes.config import ChangesConfig
from signhunter.changes.scoring import score_changes
from signhunter.changes.stage import detect_changes, road_of
from signhunter.changes.truth import year_truth
from signhunter.geo import local_en_inverse
from signhunter.synth.config import SynthConfig
from signhunter.synth.generate import world_tables

SEEDS = (7000, 7001)
SETTINGS = {
    "defaults": (ChangesConfig(), True),
    "no coverage": (ChangesConfig(), False),
    "--sigma 2": (ChangesConfig(sigma_m=2.0), True),
    "--no-align": (ChangesConfig(align=False), True),
}


def noisy(truth: pd.DataFrame, rng, bias: float, noise: float) -> pd.DataFrame:
    parts = []
    for road, g in truth.groupby("road"):
        e = rng.normal(0, noise, (len(g), 2)) + rng.normal(0, bias, 2)
        lat, lon = local_en_inverse(g["lat"].to_numpy(), g["lon"].to_numpy(), e[:, 0], e[:, 1])
        parts.append(pd.DataFrame({"segment": road, "label": g["label"].astype(str), "lat": lat,
                                   "lon": lon}))  # fmt: skip
    df = pd.concat(parts, ignore_index=True)
    df.insert(0, "sign_id", np.arange(len(df), dtype=np.int64))
    return df.assign(score=np.float32(0.9), n_detections=np.int32(5), first_frame=np.int32(0),
                     last_frame=np.int32(1), method="weighted")  # fmt: skip


def cameras(poses: pd.DataFrame, year: int) -> pd.DataFrame:
    p = poses[poses["year"] == year]
    return pd.DataFrame({"segment": [road_of(s) for s in p["segment"]],
                         "camera_lat": p["camera_lat"], "camera_lon": p["camera_lon"],
                         "camera_heading": p["camera_heading"]})  # fmt: skip


def study(worlds, bias: float, noise: float, config: ChangesConfig, coverage: bool, draws=2):
    totals: dict[str, np.ndarray] = {}
    for seed, (truth, poses) in worlds.items():
        y0, y1 = sorted(set(truth["year"]))
        for draw in range(draws):
            rng = np.random.default_rng([seed, draw])
            old, new = (noisy(year_truth(truth, y), rng, bias, noise) for y in (y0, y1))
            cams = {"old_cameras": cameras(poses, y0), "new_cameras": cameras(poses, y1)}
            table = detect_changes(old, new, config, **(cams if coverage else {})).table
            for kind, s in score_changes(table, truth, y0, y1, 15.0)["per_type"].items():
                row = np.array([s["right"], s["wrong"], s["ignored"], s["found"], s["truth"]])
                totals[kind] = totals.get(kind, 0) + row
    return totals


def main() -> None:
    worlds = {}
    for seed in SEEDS:
        w = world_tables(SynthConfig(segments=15, frames=40, years=2, seed=seed, render=False))
        worlds[seed] = (w["signs"], w["poses"])
    for bias, noise in ((0.0, 0.0), (2.0, 2.5)):
        for name, (config, coverage) in SETTINGS.items():
            t = study(worlds, bias, noise, config, coverage)
            cells = []
            for kind, (right, wrong, ignored, found, n) in t.items():
                p = right / max(right + wrong, 1)
                strict = right / max(right + wrong + ignored, 1)
                cells.append(f"{kind} p {p:.2f} ({strict:.2f}) r {found / max(n, 1):.2f} n {n}")
            print(f"bias {bias} noise {noise} | {name}: " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
