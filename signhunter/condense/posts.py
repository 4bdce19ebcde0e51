"""Signs on one post: a ``post_id`` shared by them and a ``slot`` (0 at the top).

Beyond the paper. Two condensed signs of one segment are on one post when

- their positions lie within ``post_radius_m`` of each other,
- they were seen together on one post: in at least half of the frames where both were
  detected, their boxes are stacked (they overlap horizontally by at least
  ``post_min_overlap`` of the narrower box, one above the other) or side by side (they overlap
  vertically by that share of the shorter box, their centres under 2.5 widths apart: two
  small plates mounted in a row),
- they were detected together often enough: in at least ``post_min_shared`` of the frames of
  the one detected in fewer (0: not checked, as shipped). Two signs of one post stand at one
  range, so the detector finds them in much the same frames; two posts in line from afar are
  each found in frames of their own and line up in a few. On the true boxes 0.4 refuses
  nothing; on data/val-val6 it gained one TP of 688 over off, but on data/val-val7, tracked
  with the parallax gate and at a 12 m radius, off is ahead by two (0.914 against 0.912),
- their ranges agree: in those frames, the median of ``|forward_a - forward_b| / min(forward)``
  is at most ``post_range_gap`` (0: not checked, as shipped). Two posts one behind the other
  along the road line up in the image from afar, and their ranges can tell them apart; but a
  range read from box size errs by more than that on small plates, and on six worlds the check
  split more true posts than it kept apart;
- their sizes keep their ratio: :func:`size_drift`, how far the log ratio of their box scales
  moves between the nearer and the farther half of those frames, is at most
  ``post_max_drift`` (0: not checked). Two plates of one post keep the ratio of their sizes at
  every range; of two posts at ranges ``d`` and ``d + D`` the ratio holds ``(d + D) / d`` on
  top of that, which grows as the camera closes in. Off as shipped: on the true boxes it
  refused 25 of 77 links across two posts and split none of 463 on one (0.1), but the wrong
  joins are seen in one to four shared frames, where the detector's boxes (a thin plate a few
  pixels high, a box over two stacked plates) drift as much on one post as on two: on
  data/val6 every limit from 0.1 to 0.4 lowered the post grouping.

Two signs whose labels are not akin (:func:`akin`: not one code, not catalogue partners such
as a route shield and its plaque, not one family) are held to more: they join only within
``post_radius_unakin_m`` (0: the post radius) and when stacked or side by side in at least
``post_min_together_unakin`` of their shared frames (under it they count as seen apart). Of the
truth signs of data/train within 12 m of each other, a pair of labels not akin stands on one
post 222 times and on two posts 456 times, an akin pair 897 and 351 times; and most wrong
joins of the grouping before these limits were pairs not akin on posts 4-9 m apart (a route
marker beside a warning sign, a mile marker beside a curve sign). A code the catalogue does
not know (a real photograph's ``gtsdb-12``) is akin to every code.

Posts grow from such pairs, the nearest first (union-find), but a pair joins two groups only
when their members were seen apart rarely enough: of the pairs across the two groups that lie
within the radius and shared a frame, those not stacked or side by side in most of their
shared frames (seen apart) may be at most
``post_max_against`` of them (0.34 as shipped: at most one in three; 1: any join goes
through, the connected groups; pairs that never shared a frame count neither way, and so do
pairs whose boxes stack but the shared-frame, the range or the size check refused). Without
it two pairs of boxes lined up from afar chained two posts 10.6 m apart into one (data/val2
seg_001), and moved their five members to one position. Within a post the slot is the number
of members that come before a member in most of their shared frames (stacked: the box
centre higher in the image; side by side: further left), counted from 0; ties by the mean box
centre, then by sign id. A sign alone is its own post, slot 0. ``post_id`` numbers the posts
in the order of their first sign in the table (segment, first frame), from 0. The side-by-side
relation and the left-first order were chosen on data/val and data/val2, the share of pairs
seen apart, the range and size checks and the share of shared frames (all three off as
shipped), the radius and the two limits of labels not akin on data/val-val7
(docs/results.md, "The inventory's constants on seven worlds", "Posts of labels not akin").
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
import pandas as pd

from signhunter.geo import haversine_m


def _boxes(tracks: pd.DataFrame, ids: np.ndarray) -> dict[int, pd.DataFrame]:
    """Per sign id: one box per frame (the frame's first detection), indexed by frame."""
    t = tracks[tracks["track_id"].isin(ids)].sort_values(["frame", "detection_id"])
    t = t.drop_duplicates(["track_id", "frame"])
    cols = ["frame", "x1", "y1", "x2", "y2"] + (["forward_m"] if "forward_m" in t.columns else [])
    return {int(k): g[cols].set_index("frame") for k, g in t.groupby("track_id", sort=False)}


ROW_REACH = 2.5  # side by side: centres under this many widths apart
MIN_TOGETHER = 0.5  # of the shared frames, stacked or side by side: on one post


def size_drift(a: pd.DataFrame, b: pd.DataFrame) -> float:
    """How far the log ratio of two signs' box scales (``sqrt(width * height)``) moves between
    their nearer and their farther frames: ``|median(r near) - median(r far)|`` with ``r =
    log(scale_a / scale_b)`` per frame, the frames ordered by the smaller box (the larger the
    nearer), ``n // 2`` of them in each half (0.0 for one frame). On one post the ratio is the
    ratio of the plates' sizes, the same from afar and near; of two posts at ranges ``d`` and
    ``d + D`` it is ``log((d + D) / d)`` apart from that and grows as the camera closes in."""
    if len(a) < 2:
        return 0.0
    sa = np.sqrt((a["x2"] - a["x1"]).to_numpy() * (a["y2"] - a["y1"]).to_numpy())
    sb = np.sqrt((b["x2"] - b["x1"]).to_numpy() * (b["y2"] - b["y1"]).to_numpy())
    sa, sb = np.maximum(sa, 1e-6), np.maximum(sb, 1e-6)
    ratio = np.log(sa / sb)
    order = np.argsort(-np.minimum(sa, sb), kind="stable")
    half = len(order) // 2
    return float(abs(np.median(ratio[order[:half]]) - np.median(ratio[order[-half:]])))


class PairVerdict(NamedTuple):
    """What the boxes of two signs say of them: ``together`` (on one post), ``apart`` (seen
    in shared frames and not stacked or side by side in most of them) and ``a_first``, in how
    many of the frames ``a`` comes first (higher, or further left) minus those where ``b``
    does. A pair refused by the shared-frame, the range or the size check only is neither
    together nor apart: its boxes stack, and the check doubts that they are one post without
    seeing them apart."""

    together: bool
    apart: bool
    a_first: int


def _columns(df: pd.DataFrame, names=("x1", "y1", "x2", "y2")) -> list[np.ndarray]:
    return [df[c].to_numpy() for c in names]


def stacked_frames(a: pd.DataFrame, b: pd.DataFrame, min_overlap: float):
    """``(column, row)`` over the frames shared by boxes ``a`` and ``b`` (per frame, in the
    order of ``a.index.intersection(b.index)``): stacked (overlapping horizontally by at least
    ``min_overlap`` of the narrower box) and side by side (overlapping vertically by that
    share of the shorter box, centres under ``ROW_REACH`` widths apart, and not stacked)."""
    shared = a.index.intersection(b.index)
    return _relation(_columns(a.loc[shared]), _columns(b.loc[shared]), min_overlap)


def _relation(a: list[np.ndarray], b: list[np.ndarray], min_overlap: float):
    """:func:`stacked_frames` on the shared frames' ``[x1, y1, x2, y2]`` arrays."""
    (ax1, ay1, ax2, ay2), (bx1, by1, bx2, by2) = a, b
    x_overlap = np.minimum(ax2, bx2) - np.maximum(ax1, bx1)
    y_overlap = np.minimum(ay2, by2) - np.maximum(ay1, by1)
    wa, wb = ax2 - ax1, bx2 - bx1
    narrow = np.maximum(np.minimum(wa, wb), 1e-6)
    short = np.maximum(np.minimum(ay2 - ay1, by2 - by1), 1e-6)
    xa, xb = (ax1 + ax2) / 2, (bx1 + bx2) / 2
    column = x_overlap / narrow >= min_overlap
    row = (y_overlap / short >= min_overlap) & (np.abs(xa - xb) < ROW_REACH * np.maximum(wa, wb))
    return column, row & ~column


def on_one_post(
    a: pd.DataFrame,
    b: pd.DataFrame,
    min_overlap: float,
    range_gap: float = 0.0,
    max_drift: float = 0.0,
    min_shared: float = 0.0,
    min_together: float = MIN_TOGETHER,
) -> PairVerdict:
    """Whether boxes ``a`` and ``b`` (per frame) are stacked or side by side in at least
    ``min_together`` of their shared frames (:func:`stacked_frames`; under it they were seen
    apart); and, ``min_shared`` > 0, detected together in at least
    that share of the frames of the one with fewer; and, ``range_gap`` > 0 with a
    ``forward_m`` column, at ranges whose median relative difference in those frames is at most
    ``range_gap``; and, ``max_drift`` > 0, with a :func:`size_drift` over those frames of at
    most ``max_drift``."""
    shared = a.index.intersection(b.index)
    if not len(shared):
        return PairVerdict(False, False, 0)
    n_a, n_b = len(a), len(b)
    a, b = a.loc[shared], b.loc[shared]
    ca, cb = _columns(a), _columns(b)
    column, row = _relation(ca, cb, min_overlap)
    both = column | row
    if both.sum() < min_together * len(shared):
        return PairVerdict(False, True, 0)
    if len(shared) < min_shared * min(n_a, n_b):
        return PairVerdict(False, False, 0)
    if range_gap > 0 and "forward_m" in a.columns and "forward_m" in b.columns:
        fa, fb = a["forward_m"].to_numpy(np.float64), b["forward_m"].to_numpy(np.float64)
        rel = np.abs(fa - fb)[both] / np.maximum(np.minimum(fa, fb)[both], 1.0)
        if np.median(rel) > range_gap:
            return PairVerdict(False, False, 0)
    if max_drift > 0 and size_drift(a[both], b[both]) > max_drift:
        return PairVerdict(False, False, 0)
    xa, xb = (ca[0] + ca[2]) / 2, (cb[0] + cb[2]) / 2
    ya, yb = (ca[1] + ca[3]) / 2, (cb[1] + cb[3]) / 2
    first = (column & (ya < yb)) | (row & (xa < xb))
    second = (column & (ya > yb)) | (row & (xa > xb))
    return PairVerdict(True, False, int(first.sum() - second.sum()))


def group_posts(tracks: pd.DataFrame, signs: pd.DataFrame, params) -> tuple[np.ndarray, np.ndarray]:
    """``(post_id, slot)`` per row of ``signs`` (module docstring); ``tracks`` the stitched
    tracks (``track_id`` = ``sign_id``)."""
    n = len(signs)
    ids = signs["sign_id"].to_numpy(np.int64)
    boxes = _boxes(tracks, ids)
    above: dict[tuple[int, int], int] = {}  # (i, j) -> > 0: i before j (pairs on one post)
    apart: set[tuple[int, int]] = set()  # (i, j), i < j: shared frames, not stacked in most
    links: list[tuple[float, int, int]] = []  # (distance, i, j): the pairs on one post
    lat = signs["lat"].to_numpy(np.float64)
    lon = signs["lon"].to_numpy(np.float64)
    labels = signs["label"].astype(str).to_numpy()
    for idx in signs.groupby(signs["segment"].astype(str), sort=False).indices.values():
        if len(idx) < 2:
            continue
        d = haversine_m(lat[idx, None], lon[idx, None], lat[None, idx], lon[None, idx])
        for a, b in zip(*np.triu_indices(len(idx), k=1), strict=True):
            i, j = int(idx[a]), int(idx[b])
            if d[a, b] > params.post_radius_m or ids[i] not in boxes or ids[j] not in boxes:
                continue
            kin = akin(labels[i], labels[j])
            if not kin and 0 < params.post_radius_unakin_m < d[a, b]:
                continue
            verdict = on_one_post(
                boxes[ids[i]],
                boxes[ids[j]],
                params.post_min_overlap,
                params.post_range_gap,
                params.post_max_drift,
                params.post_min_shared,
                MIN_TOGETHER if kin else max(MIN_TOGETHER, params.post_min_together_unakin),
            )
            if verdict.together:
                links.append((float(d[a, b]), i, j))
                above[i, j], above[j, i] = verdict.a_first, -verdict.a_first
            elif verdict.apart:
                apart.add((min(i, j), max(i, j)))
    post_id = np.zeros(n, dtype=np.int64)
    slot = np.zeros(n, dtype=np.int32)
    for number, group in enumerate(_join(n, links, above, apart, params.post_max_against)):
        post_id[group] = number
        if len(group) == 1:
            continue
        wins = {i: sum(above.get((i, j), 0) > 0 for j in group) for i in group}
        centre = {i: _mean_centre(boxes.get(int(ids[i]))) for i in group}
        order = sorted(group, key=lambda i: (-wins[i], centre[i], int(ids[i])))
        for k, i in enumerate(order):
            slot[i] = k
    return post_id, slot


def akin(a: str, b: str) -> bool:
    """Whether labels ``a`` and ``b`` are akin: one code, catalogue partners (a route shield and
    its plaque) or one family; a code the catalogue does not know is akin to every code."""
    if a == b:
        return True
    known = _catalogue()
    ca, cb = known.get(a), known.get(b)
    if ca is None or cb is None:
        return True
    return b in ca.partners or a in cb.partners or ca.family == cb.family


@lru_cache(maxsize=1)
def _catalogue() -> dict:
    from signhunter.synth.catalogue import catalogue

    return {c.code: c for c in catalogue()}


def _join(n: int, links, together, apart, max_apart: float) -> list[list[int]]:
    """The posts, each a list of row numbers, in the order of their first row: groups joined
    along ``links`` (the nearest first) where at most ``max_apart`` of the pairs across the
    two groups that were seen (``together`` or ``apart``) were seen apart."""
    group = list(range(n))  # row -> its group's key
    members = {i: [i] for i in range(n)}
    for _, i, j in sorted(links):
        gi, gj = group[i], group[j]
        if gi == gj:
            continue
        cross = [(min(p, q), max(p, q)) for p in members[gi] for q in members[gj]]
        n_apart = sum(c in apart for c in cross)
        if n_apart > max_apart * (n_apart + sum(c in together for c in cross)):
            continue
        for k in members[gj]:
            group[k] = gi
        members[gi] += members.pop(gj)
    return sorted(members.values(), key=min)


def _mean_centre(b: pd.DataFrame | None) -> float:
    if b is None or b.empty:
        return 0.0
    return float(((b["y1"] + b["y2"]) / 2).mean())
