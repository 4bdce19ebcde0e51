"""How well the post cues tell two posts apart, on the truth alone (docs/results.md).

Worlds of their own seeds (9000-9007 by default; geometry only: no pixels, no detector). Every
pair of boxed truth signs of one segment within ``--radius`` metres of each other that shared a
frame is put to :func:`signhunter.condense.posts.on_one_post` on its true boxes: stacked or
side by side in most shared frames (``post_min_overlap`` 0.7, the shipped one), and then to the
size drift (:func:`signhunter.condense.posts.size_drift`) and the share of shared frames
(``post_min_shared``). Printed: the pairs on one true post and on two, how many of each the
stacking links, and how many of the links across two posts each drift limit and each least
share refuses, against how many on one post it splits.

    .venv/bin/python -m benchmarks.post_cues            # about half a minute a world
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from signhunter.condense.posts import on_one_post, size_drift, stacked_frames
from signhunter.geo import haversine_m
from signhunter.synth.config import SynthConfig
from signhunter.synth.generate import world_tables

SEEDS = tuple(range(9000, 9008))
DRIFTS = (0.1, 0.15, 0.2, 0.25, 0.3, 0.4)
SHARES = (0.4, 0.5, 0.6, 0.7, 0.8)


def post_pairs(
    annotations: pd.DataFrame, signs: pd.DataFrame, radius_m: float, min_overlap: float
) -> pd.DataFrame:
    """One row per pair of boxed signs of one segment (and survey year, where the annotations
    have one) within ``radius_m`` that shared a frame:
    ``sign_a``, ``sign_b``, ``distance_m`` (true), ``same_post`` (truth), ``linked``
    (:func:`on_one_post` on the true boxes), ``drift`` (:func:`size_drift` over the shared
    frames where the boxes are stacked or side by side, as ``on_one_post`` measures it) and
    ``shared_share`` (the shared frames over the frames of the less-seen one, the share
    ``post_min_shared`` bounds)."""
    cols = ["frame", "x1", "y1", "x2", "y2"]
    rows = []
    truth = signs.set_index("sign_id")
    keys = ["segment", "year"] if "year" in annotations.columns else ["segment"]
    for key, g in annotations.groupby(keys, sort=True):  # a survey's frames of one segment
        seg = key[0]
        boxes = {
            k: b.drop_duplicates("frame")[cols].set_index("frame") for k, b in g.groupby("sign_id")
        }
        ids = np.array(sorted(boxes))
        t = truth.loc[ids]
        d = haversine_m(
            t["lat"].to_numpy()[:, None],
            t["lon"].to_numpy()[:, None],
            t["lat"].to_numpy()[None, :],
            t["lon"].to_numpy()[None, :],
        )
        post = t["post_id"].to_numpy()
        for i in range(len(ids)):
            for j in range(i + 1, len(ids)):
                a, b = boxes[ids[i]], boxes[ids[j]]
                shared = a.index.intersection(b.index)
                if d[i, j] > radius_m or not len(shared):
                    continue
                linked = on_one_post(a, b, min_overlap).together
                column, row = stacked_frames(a, b, min_overlap)
                both = column | row
                rows.append(
                    {
                        "segment": seg,
                        "sign_a": ids[i],
                        "sign_b": ids[j],
                        "distance_m": float(d[i, j]),
                        "same_post": bool(post[i] == post[j]),
                        "linked": bool(linked),
                        "drift": size_drift(a.loc[shared][both], b.loc[shared][both]),
                        "shared_share": len(shared) / min(len(a), len(b)),
                    }
                )
    return pd.DataFrame(
        rows,
        columns=[
            "segment",
            "sign_a",
            "sign_b",
            "distance_m",
            "same_post",
            "linked",
            "drift",
            "shared_share",
        ],
    )


def refusal_table(pairs: pd.DataFrame, cue: str, limits, refused) -> pd.DataFrame:
    """Per limit of a cue (a column of ``pairs``), of the linked pairs: those across two posts
    it refuses (``kept_apart``) and those on one post it refuses (``split``); ``refused(values,
    limit)`` says which."""
    linked = pairs[pairs["linked"]]
    same, other = linked[linked["same_post"]], linked[~linked["same_post"]]
    return pd.DataFrame(
        {
            "limit": list(limits),
            "kept_apart": [int(refused(other[cue], m).sum()) for m in limits],
            "split": [int(refused(same[cue], m).sum()) for m in limits],
        }
    )


def drift_table(pairs: pd.DataFrame, drifts=DRIFTS) -> pd.DataFrame:
    """:func:`refusal_table` of the size drift: a most, refusing a drift above it."""
    return refusal_table(pairs, "drift", drifts, lambda v, m: v > m)


def shared_table(pairs: pd.DataFrame, shares=SHARES) -> pd.DataFrame:
    """:func:`refusal_table` of the share of shared frames: a least, refusing one below it."""
    return refusal_table(pairs, "shared_share", shares, lambda v, m: v < m)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    ap.add_argument("--radius", type=float, default=15.0)
    ap.add_argument("--min-overlap", type=float, default=0.7)
    args = ap.parse_args(argv)
    parts = []
    for seed in args.seeds:
        world = world_tables(SynthConfig(segments=6, frames=60, seed=seed))
        ann = world["annotations"]
        parts.append(
            post_pairs(ann, world["signs"], args.radius, args.min_overlap).assign(seed=seed)
        )
    pairs = pd.concat(parts, ignore_index=True)
    for same, name in ((True, "one post"), (False, "two posts")):
        p = pairs[pairs["same_post"] == same]
        print(f"pairs on {name}: {len(p)}, linked by the stacking {int(p['linked'].sum())}")
    lk = pairs[pairs["linked"]]
    n_same, n_other = int(lk["same_post"].sum()), int((~lk["same_post"]).sum())
    for cue, quantiles, name, table in (
        ("drift", (0.5, 0.9, 1.0), "max_drift", drift_table(pairs)),
        ("shared_share", (0.0, 0.1, 0.5), "min_shared", shared_table(pairs)),
    ):
        for same, where in ((True, "one post"), (False, "two posts")):
            q = np.quantile(lk.loc[lk["same_post"] == same, cue], quantiles)
            print(
                f"{cue} of linked pairs on {where}: "
                + ", ".join(f"{int(p * 100)} % {v:.3f}" for p, v in zip(quantiles, q, strict=True))
            )
        for r in table.itertuples(index=False):
            print(
                f"{name} {r.limit:.2f}: keeps apart {r.kept_apart} of the {n_other} links across "
                f"two posts, splits {r.split} of the {n_same} on one"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
