"""The held-out split of every trainer: by segment and by geography, box-only sets in blocks.

Segments whose camera tracks come within ``split_radius_m`` of each other (the same road
surveyed in two years, two halves of one drive) are one group, and whole groups go to training
or test, so one physical sign never sits on both sides (:func:`split_segments`). A box-only
set of photographs (no positions) is cut into blocks of consecutive frames, each block a
pseudo-segment (:func:`cut_blocks`); each source of a mixed run is split on its own
(:func:`split_sources`). :func:`unboxed_regions` turns a model's confident detections that
overlap no box of a box-only set into ignore boxes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd


def split_segments(frames: pd.DataFrame, test_fraction: float, radius_m: float, seed: int):
    """``(train, test)`` segment names: geographic groups (tracks within ``radius_m``) shuffled
    with ``seed``; test gets whole groups until it holds ``test_fraction`` of the frames."""
    from scipy.spatial import cKDTree

    from signhunter.geo import local_en

    names = sorted(frames["segment"].unique())
    if test_fraction <= 0 or len(names) < 2:
        return names, []
    lat0 = float(np.nan_to_num(frames["camera_lat"].mean()))
    lon0 = float(np.nan_to_num(frames["camera_lon"].mean()))
    parent = list(range(len(names)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    trees = []
    for name in names:
        f = frames[frames["segment"] == name]
        lat, lon = f["camera_lat"].to_numpy(np.float64), f["camera_lon"].to_numpy(np.float64)
        ok = np.isfinite(lat) & np.isfinite(lon)  # a box-only block is a group of its own
        e, n = local_en(lat0, lon0, lat[ok], lon[ok])
        trees.append(cKDTree(np.stack([e, n], axis=1)) if ok.any() else None)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if trees[i] is None or trees[j] is None:
                continue
            if trees[i].count_neighbors(trees[j], radius_m) > 0:
                parent[find(i)] = find(j)
    groups: dict[int, list[str]] = {}
    for i, name in enumerate(names):
        groups.setdefault(find(i), []).append(name)
    order = list(groups.values())
    rng = np.random.default_rng(seed)
    rng.shuffle(order)
    counts = frames["segment"].value_counts()
    want = test_fraction * len(frames)
    test, have = [], 0
    for g in order[:-1]:  # at least one group stays for training
        if have >= want:
            break
        test += g
        have += int(sum(counts[s] for s in g))
    train = sorted(s for g in order for s in g if s not in test)
    return train, sorted(test)


BLOCK_SEP = "#"


def box_only_segments(frames: pd.DataFrame) -> set[str]:
    """Segments none of whose frames has a camera position (photographs with boxes only)."""
    has = frames["camera_lat"].notna().groupby(frames["segment"]).any()
    return set(has.index[~has.to_numpy()])


def cut_blocks(frames, annotations, roots, block_frames: int):
    """Box-only segments cut into blocks of ``block_frames`` consecutive frames (in frame order),
    each a segment of its own named ``SEGMENT#KKK`` for the split: neighbouring photographs of
    one drive show the same place, so they stay on one side. ``(frames, annotations, roots)``."""
    boxed = box_only_segments(frames)
    if not boxed:
        return frames, annotations, roots
    frames = frames.copy()
    mask = frames["segment"].isin(boxed).to_numpy()
    order = frames[mask].groupby("segment", sort=False)["frame"].rank(method="first") - 1
    block = (order.to_numpy() // block_frames).astype(int)
    renamed = [
        f"{s}{BLOCK_SEP}{b:03d}" for s, b in zip(frames.loc[mask, "segment"], block, strict=True)
    ]
    key = dict(
        zip(
            zip(frames.loc[mask, "segment"], frames.loc[mask, "image"], strict=True),
            renamed,
            strict=True,
        )
    )
    frames.loc[mask, "segment"] = renamed
    annotations = annotations.copy()
    amask = annotations["segment"].isin(boxed).to_numpy()
    annotations.loc[amask, "segment"] = [
        key.get(k, f"{k[0]}{BLOCK_SEP}?")
        for k in zip(
            annotations.loc[amask, "segment"], annotations.loc[amask, "image"], strict=True
        )
    ]
    roots = dict(roots) | {n: roots[n.rsplit(BLOCK_SEP, 1)[0]] for n in set(renamed)}
    return frames, annotations, roots


@dataclass
class SourceSplit:
    """The tables with box-only segments cut into blocks, and each source's train/test split."""

    frames: pd.DataFrame
    annotations: pd.DataFrame
    roots: dict[str, Path]
    names: list[str]
    weights: list[float]
    train: list[list[str]]  # per source
    test: list[list[str]]

    @property
    def train_segments(self) -> list[str]:
        return [s for t in self.train for s in t]

    @property
    def test_segments(self) -> list[str]:
        return [s for t in self.test for s in t]


def split_sources(
    frames: pd.DataFrame,
    annotations: pd.DataFrame,
    roots: dict[str, Path],
    sources: list[tuple[str, list[str], float]] | None,
    test_fraction: float,
    radius_m: float,
    seed: int,
    block_frames: int,
) -> SourceSplit:
    """Box-only segments cut into blocks (:func:`cut_blocks`), then each source (name, its
    segments, mixing weight; default one source of everything) split on its own by
    :func:`split_segments`, so each gives ``test_fraction`` of its frames to test. The detector
    and the crop classifier call it with the same settings and hold out the same frames."""
    if sources is None:
        sources = [("data", sorted(frames["segment"].unique()), 1.0)]
    frames, annotations, roots = cut_blocks(frames, annotations, roots, block_frames)
    parent = frames["segment"].str.rsplit(BLOCK_SEP, n=1).str[0]
    blocks_of = {k: sorted(set(v)) for k, v in frames.groupby(parent)["segment"]}
    train, test = [], []
    for _, segs, _ in sources:
        names = [b for s in segs for b in blocks_of.get(s, [s])]
        tr, te = split_segments(
            frames[frames["segment"].isin(names)], test_fraction, radius_m, seed
        )
        train.append(tr)
        test.append(te)
    return SourceSplit(
        frames,
        annotations,
        roots,
        [n for n, _, _ in sources],
        [float(w) for _, _, w in sources],
        train,
        test,
    )


def split_training(frames, annotations, roots, sources, tc) -> SourceSplit:
    """:func:`split_sources` with a training config's split settings (``test_fraction``,
    ``split_radius_m``, ``seed``, ``block_frames``): the detector's and the crop classifier's."""
    return split_sources(
        frames,
        annotations,
        roots,
        sources,
        tc.test_fraction,
        tc.split_radius_m,
        tc.seed,
        tc.block_frames,
    )


def unboxed_regions(
    detections: pd.DataFrame,
    annotations: pd.DataFrame,
    frames: pd.DataFrame,
    min_score: float,
    max_iou: float = 0.3,
) -> pd.DataFrame:
    """Annotation rows with ``ignore`` set for every detection of a box-only frame whose "a
    sign is here" score (:func:`~signhunter.detect.stage.sign_here_score`) is at least
    ``min_score`` and that overlaps no annotated box (IoU < ``max_iou``): a sign the set does
    not box (GTSDB boxes 43 classes), which training must not teach as background."""
    from signhunter.boxes import box_iou
    from signhunter.detect.stage import sign_here_score

    boxed = box_only_segments(frames)
    # "a sign is here" (det x sign of a two-stage table), not the class score: a sign the set
    # does not box is one of no class the classifier knows, so its class probability is low
    here = sign_here_score(detections)
    d = detections[detections["segment"].isin(boxed) & (here >= min_score)]
    truth = {k: g for k, g in annotations.groupby(["segment", "image"], sort=False)}
    cols = ["x1", "y1", "x2", "y2"]
    rows = []
    for key, g in d.groupby(["segment", "image"], sort=False):
        t = truth.get(key)
        boxes = g[cols].to_numpy(np.float64)
        if t is not None and len(t):
            boxes = boxes[box_iou(boxes, t[cols].to_numpy(np.float64)).max(axis=1) < max_iou]
        for k, b in enumerate(boxes):
            rows.append(
                {
                    "segment": key[0],
                    "image": key[1],
                    "sign_id": f"{key[1]}#unboxed{k}",
                    "label": "unboxed",
                    "x1": b[0],
                    "y1": b[1],
                    "x2": b[2],
                    "y2": b[3],
                    "ignore": True,
                }
            )
    return pd.DataFrame(rows, columns=["segment", "image", "sign_id", "label", *cols, "ignore"])
