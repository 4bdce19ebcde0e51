"""Stitching broken tracks before condensing: one sign, one track.

At one frame a second a sign is seen in about six frames; a track that loses it (a miss longer
than the tracker's ``max_gap``, or one wrong association) leaves two tracks of the same sign,
and condensing turns them into two signs a few metres apart: one true positive and one false
positive. Two tracks whose signs (the weighted average of their detections, docs/condense.md)
lie within ``stitch_radius_m`` of each other are the same sign when either

- they **never share a frame** (two detections in one frame are two signs: a pair of identical
  signs on both sides of a road, or two of an assembly) and carry **look-alike** labels
  (:func:`look_alike`): of one MUTCD series (the code before its last dash) and, where the sign
  catalogue knows both codes, of one shape and colours. ``D10-1``, ``D10-2`` and ``D10-3`` are
  the mile markers 1, 2 and 3, one green plate whose digit the classifier misreads from afar;
  ``R2-125`` and ``R2-135`` two speed limits; ``R1-1`` (STOP, a red octagon) and ``R1-2``
  (YIELD, a white triangle) are one series but never alike. With ``stitch_series`` off the
  labels must be equal. Every track of a stitched group must be alike with every other that
  shares no frame with it; or
- in **every frame they share, their boxes overlap** by an IoU of at least
  ``stitch_overlap_iou``, whatever their labels: one sign boxed twice in one frame (a second
  box the class-wise suppression kept because the classifier named it otherwise). Two signs
  of an assembly stand side by side or one above the other and never overlap so (0: off).

A sign seen only from afar, in two or three frames, has a position that is uncertain along
its line of sight by several metres (the range is read from the box's size), so two pieces of
its track can lie 10-25 m apart. Pairs farther apart than ``stitch_radius_m`` but within
``stitch_max_m`` are candidates too when their positions agree within the pieces' own errors:
``d^2 = D^T (C_a + C_b)^-1 D <= stitch_gate`` with ``D`` the east/north difference and ``C``
each piece's covariance (:func:`piece_covariance`: the spread of its detections' positions and
the ray model of :mod:`signhunter.condense.inventory`, without the camera GPS error, which
pieces seconds apart share).

Pairs within ``stitch_radius_m`` are joined closest first, then the gated ones in the order of
``d^2``; a join is refused when the joined tracks would break either rule (union-find over
clusters, each keeping its boxes per frame). The series rule, the overlap rule and its 0.5
were chosen on data/val and data/val2 (docs/results.md, "Duplicates"), the gate and its
``stitch_max_m`` on the same worlds (docs/results.md, "Stitching within the tracks' own errors").

Input contract: a ``tracks`` DataFrame (the ``tracks`` table's columns); returns the same rows
with ``track_id`` replaced by the smallest id of each stitched group (other ids unchanged).
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from signhunter.boxes import box_iou
from signhunter.condense.base import Track
from signhunter.condense.config import CondenseConfig
from signhunter.condense.inventory import InventoryParams, load_inventory, position_covariance
from signhunter.condense.weighted import WeightedAverage, detection_weights
from signhunter.geo import haversine_m, local_en


def label_series(label: str) -> str:
    """The MUTCD series of a code: what comes before its last dash (``D10-2`` -> ``D10``;
    a label without a dash is its own series)."""
    head, dash, _ = str(label).rpartition("-")
    return head if dash and head else str(label)


def look_alike(label: str) -> tuple:
    """What a code can be misread for: its MUTCD series (:func:`label_series`) and, where the
    sign catalogue (:mod:`signhunter.synth.catalogue`, MUTCD 2009 shapes and sheeting) knows
    the code, its shape and colours. Two codes are alike when their keys are equal."""
    look = _looks().get(str(label))
    return (label_series(label),) if look is None else (label_series(label), *look)


@lru_cache(maxsize=1)
def _looks() -> dict[str, tuple]:
    from signhunter.synth.catalogue import catalogue

    return {c.code: (c.shape, c.background, c.legend_colour) for c in catalogue()}


def close_pairs(info: list, members: list[int], radius_m: float) -> list[tuple[int, int, float]]:
    """The pairs of ``members`` (indices into ``info``, one segment's tracks) whose signs lie
    within ``radius_m``, closest first, each with its Haversine distance (candidates from a k-d
    tree in the flat frame about the first sign, so a long segment's thousands of tracks cost
    no n x n matrix)."""
    if len(members) < 2:
        return []
    lat = np.array([info[i][3] for i in members])
    lon = np.array([info[i][4] for i in members])
    east, north = local_en(lat[0], lon[0], lat, lon)
    xy = np.column_stack([np.asarray(east, np.float64), np.asarray(north, np.float64)])
    cand = cKDTree(xy).query_pairs(radius_m * 1.01 + 0.01, output_type="ndarray")
    if not len(cand):
        return []
    a, b = cand[:, 0], cand[:, 1]
    d = haversine_m(lat[a], lon[a], lat[b], lon[b])
    keep = d <= radius_m
    a, b, d = a[keep], b[keep], d[keep]
    order = np.lexsort((b, a, d))  # closest first; ties in index order, as before
    return [(members[a[k]], members[b[k]], float(d[k])) for k in order]


def piece_covariance(
    track: Track, lat: float, lon: float, config: CondenseConfig, params: InventoryParams
) -> np.ndarray:
    """The 2x2 east/north covariance (m^2) of one track's weighted-average position for the
    stitch gate: :func:`~signhunter.condense.inventory.position_covariance` with the camera
    GPS term and the ellipse calibration left out (both are common to two pieces of one sign)."""
    own = replace(params, gps_sigma_m=0.0, ellipse_scale=1.0)
    return position_covariance(track, lat, lon, detection_weights(track, config.weight_d0_m), own)


def gated_pairs(
    info: list, members: list[int], covs: dict[int, np.ndarray], config: CondenseConfig
) -> list[tuple[int, int]]:
    """The candidate pairs of ``members`` in the order they are tried: those within
    ``stitch_radius_m``, closest first; then those within ``stitch_max_m`` whose Mahalanobis
    ``d^2`` under the sum of their covariances (``covs``, by track id) is at most
    ``stitch_gate``, smallest first."""
    radius, gate = config.stitch_radius_m, config.stitch_gate
    reach = max(radius, config.stitch_max_m) if gate > 0 else radius
    near, gated = [], []
    for ia, ib, dist in close_pairs(info, members, reach):
        a, b = info[ia], info[ib]
        if dist <= radius:
            near.append((ia, ib))
            continue
        east, north = local_en(a[3], a[4], np.array([b[3]]), np.array([b[4]]))
        diff = np.array([float(east[0]), float(north[0])])
        try:
            d2 = float(diff @ np.linalg.solve(covs[a[0]] + covs[b[0]], diff))
        except np.linalg.LinAlgError:
            continue  # a degenerate covariance says nothing: no join beyond the radius
        if np.isfinite(d2) and d2 <= gate:
            gated.append((d2, ia, ib))
    gated.sort()
    return near + [(ia, ib) for _, ia, ib in gated]


def _frame_boxes(group: pd.DataFrame) -> dict[int, np.ndarray]:
    xy = group[["frame", "x1", "y1", "x2", "y2"]].to_numpy(np.float64)
    return {int(f): xy[xy[:, 0] == f, 1:] for f in np.unique(xy[:, 0])}


def stitch_tracks(
    tracks: pd.DataFrame, config: CondenseConfig, params: InventoryParams | None = None
) -> tuple[pd.DataFrame, int]:
    """``(tracks with stitched track ids, number of joins)``; no-op when
    ``config.stitch_radius_m`` is 0. ``params``: the ray model of the gate's covariances
    (None: the shipped inventory parameters, read only when the gate is on)."""
    radius = config.stitch_radius_m
    if radius <= 0 or tracks.empty:
        return tracks, 0
    gate = config.stitch_gate > 0 and config.stitch_max_m > radius
    if gate and params is None:
        params = load_inventory()
    weighted = WeightedAverage()
    info = []  # (track_id, segment, label, lat, lon)
    covs: dict[int, np.ndarray] = {}  # track id -> covariance of its position (gate only)
    boxes: dict[int, dict[int, np.ndarray]] = {}  # cluster root -> frame -> its boxes
    looks: dict[int, list[tuple[frozenset, object]]] = {}  # root -> (frames, key) per track
    for track_id, group in tracks.groupby("track_id", sort=True):
        track = Track.from_frame(int(track_id), str(group["segment"].iloc[0]), group)
        est = weighted.estimate(track, config)
        info.append((int(track_id), track.segment, est.label, est.lat, est.lon))
        boxes[int(track_id)] = _frame_boxes(group)
        if gate:
            covs[int(track_id)] = piece_covariance(track, est.lat, est.lon, config, params)
    key = look_alike if config.stitch_series else str
    for t in info:
        looks[t[0]] = [(frozenset(boxes[t[0]]), key(t[2]))]
    parent = {t[0]: t[0] for t in info}

    def root(t: int) -> int:
        while parent[t] != t:
            parent[t] = parent[parent[t]]
            t = parent[t]
        return t

    def joinable(ra: int, rb: int) -> bool:
        """Every shared frame's boxes overlap, and every pair of tracks across the two groups
        that shares no frame is alike."""
        shared = boxes[ra].keys() & boxes[rb].keys()
        iou = config.stitch_overlap_iou
        if shared and not (
            iou > 0 and all(box_iou(boxes[ra][f], boxes[rb][f]).min() >= iou for f in shared)
        ):
            return False
        return all(ka == kb for fa, ka in looks[ra] for fb, kb in looks[rb] if not fa & fb)

    joins = 0
    by_segment: dict[str, list[int]] = {}
    for i, t in enumerate(info):
        by_segment.setdefault(t[1], []).append(i)
    for members in by_segment.values():
        for ia, ib in gated_pairs(info, members, covs, config):
            ra, rb = root(info[ia][0]), root(info[ib][0])
            if ra == rb or not joinable(ra, rb):
                continue  # already one; or two signs (apart in a shared frame, other labels)
            keep, drop = min(ra, rb), max(ra, rb)
            parent[drop] = keep
            looks[keep] += looks.pop(drop)
            for f, bx in boxes.pop(drop).items():
                boxes[keep][f] = np.vstack([boxes[keep][f], bx]) if f in boxes[keep] else bx
            joins += 1
    if not joins:
        return tracks, 0
    out = tracks.copy()
    out["track_id"] = np.array([root(int(t)) for t in out["track_id"]], dtype=np.int64)
    return out, joins
