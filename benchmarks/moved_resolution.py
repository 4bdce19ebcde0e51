"""How precisely two surveys must place a sign for a move of 1.5-6 m to be told from noise.

The synthetic world moves a post by a distance drawn from ``moved_m`` (1.5-6 m, docs/synth.md)
in any direction. Two surveys of an unchanged sign differ by their own errors: per axis a
normal of sigma ``s`` (after the road's offset is removed). A detector of moves can only cut
the distance between the two positions at some ``t``: a moved sign is found when its measured
displacement exceeds ``t``, an unchanged one is called moved when its noise does. With ``ratio``
moved signs per unchanged one (the truth-derived study's 44 / 682, docs/results.md), the best
recall at a precision of at least 0.8, over every cut, is what any test on the two positions
can reach; it is printed for a range of ``s``::

    python -m benchmarks.moved_resolution [--changes CHANGES.parquet ...]

With ``--changes``, the per-axis sigma of the unchanged pairs' aligned displacement
(``east_m``, ``north_m``; 1.4826 x the median absolute deviation) is measured on each table:
what the pipeline's surveys give.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd


def best_recall(sigma: float, ratio: float, lo: float, hi: float, n: int, seed: int) -> dict:
    """The best recall of moved signs at precision >= 0.8 over every cut (module docstring)."""
    rng = np.random.default_rng(seed)
    noise = np.hypot(*rng.normal(0.0, sigma, (2, n)))
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    dist = rng.uniform(lo, hi, n)
    moved = np.hypot(
        dist * np.cos(angle) + rng.normal(0.0, sigma, n),
        dist * np.sin(angle) + rng.normal(0.0, sigma, n),
    )
    best = {"sigma_m": sigma, "recall": 0.0, "cut_m": None}
    for cut in np.linspace(0.1, 3.0 * hi, 600):
        recall = float((moved > cut).mean())
        false = float((noise > cut).mean())
        if recall == 0.0:
            continue
        precision = recall * ratio / (recall * ratio + false)
        if precision >= 0.8 and recall > best["recall"]:
            best = {"sigma_m": sigma, "recall": recall, "cut_m": float(cut)}
    return best


def measured_sigma(changes: pd.DataFrame) -> dict:
    """Per-axis robust sigma of the unchanged pairs' aligned displacement."""
    u = changes[changes["change"] == "unchanged"]
    d = np.concatenate([u["east_m"].to_numpy(np.float64), u["north_m"].to_numpy(np.float64)])
    d = d[np.isfinite(d)]
    sigma = float(1.4826 * np.median(np.abs(d - np.median(d)))) if len(d) else None
    return {"unchanged_pairs": int(len(u)), "sigma_m": sigma}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--changes", type=Path, nargs="*", default=[])
    parser.add_argument("--ratio", type=float, default=44 / 682)
    parser.add_argument("--moved", type=float, nargs=2, default=(1.5, 6.0))
    parser.add_argument("--samples", type=int, default=200_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    out = {"bound": [], "measured": {}}
    for sigma in (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.5):
        row = best_recall(sigma, args.ratio, *args.moved, args.samples, args.seed)
        out["bound"].append(row)
    for path in args.changes:
        out["measured"][str(path)] = measured_sigma(pd.read_parquet(path))
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
