"""Joining the pieces of one sign's track after a segment's frames are tracked.

The frame-to-frame pass (``track.stage``) ends a track once it has been missed for more than
``max_gap`` frames, and starts a second one when the sign comes back, or when one pairing went
to the wrong detection: on the detector's true detections a fifth of the signs are left in two
or more pieces. A piece is joined to a later one of the same segment when

* they never share a frame (two detections of one frame are two signs);
* the later one starts at most ``stitch_gap`` frames after the earlier one ends;
* their labels agree (each piece's score-weighted majority label);
* their positions, each the mean of its detections weighted by ``1 / forward range`` (the near
  sightings are the precise ones), lie within ``stitch_radius_m``;
* and, the assembly cue (``track.assembly``), the two never stood differently to a third track:
  the chevron that was left of C is not joined to the one that was right of C.

Joins are taken closest first and chain the pieces in time order (each piece has at most one
successor and one predecessor). Arrays in, track ids out: no frames are read.
"""

from __future__ import annotations

import numpy as np

from signhunter.geo import local_en
from signhunter.track.assembly import LayoutMemory


def stitch_pieces(
    track_ids: np.ndarray,
    frame: np.ndarray,
    lat: np.ndarray,
    lon: np.ndarray,
    forward_m: np.ndarray,
    label: np.ndarray,
    score: np.ndarray,
    memory: LayoutMemory,
    radius_m: float,
    max_gap: int,
) -> tuple[np.ndarray, int]:
    """``(track ids with each chain of pieces under its first piece's id, joins made)`` for the
    detections of one segment (module docstring); arrays are per detection."""
    ids = np.unique(track_ids)
    if len(ids) < 2 or radius_m <= 0:
        return track_ids, 0
    east, north = local_en(lat, lon, float(np.mean(lat)), float(np.mean(lon)))
    weight = 1.0 / np.maximum(np.asarray(forward_m, np.float64), 1.0)
    pieces = {}
    for t in ids:
        rows = np.flatnonzero(track_ids == t)
        w = weight[rows] / weight[rows].sum()
        votes: dict = {}
        for lab, s in zip(label[rows], score[rows], strict=True):
            votes[lab] = votes.get(lab, 0.0) + float(s)
        pieces[int(t)] = {
            "first": int(frame[rows].min()),
            "last": int(frame[rows].max()),
            "frames": set(frame[rows].tolist()),
            "label": max(votes.items(), key=lambda kv: (kv[1], str(kv[0])))[0],
            "xy": (float(np.sum(w * east[rows])), float(np.sum(w * north[rows]))),
        }
    candidates = []
    for a, pa in pieces.items():
        for b, pb in pieces.items():
            gap = pb["first"] - pa["last"]
            if a == b or not 0 < gap <= max_gap + 1 or pa["label"] != pb["label"]:
                continue
            d = float(np.hypot(pa["xy"][0] - pb["xy"][0], pa["xy"][1] - pb["xy"][1]))
            if d <= radius_m and not pa["frames"] & pb["frames"]:
                candidates.append((d, a, b))
    successor, predecessor = {}, {}
    head = {t: t for t in pieces}  # piece -> first piece of its chain
    stances = memory.stances()
    joins = 0
    for _, a, b in sorted(candidates):
        if a in successor or b in predecessor or head[a] == head[b]:
            continue
        if _disagree(_chain(head[a], successor), _chain(b, successor), stances, head):
            continue
        successor[a], predecessor[b] = b, a
        for t in _chain(b, successor):
            head[t] = head[a]
        joins += 1
    out = np.array([head[int(t)] for t in track_ids], dtype=np.int64)
    return out, joins


def _chain(start: int, successor: dict) -> list[int]:
    out = [start]
    while out[-1] in successor:
        out.append(successor[out[-1]])
    return out


def _disagree(chain_a, chain_b, stances, head) -> bool:
    """Whether some third chain stood one way to a piece of ``chain_a`` and another way to a
    piece of ``chain_b`` (the relations read per chain of the other piece)."""

    def of(chain):
        seen: dict[int, set] = {}
        for t in chain:
            for other, rel in stances.get(t, {}).items():
                seen.setdefault(head[other], set()).add(rel)
        return seen

    sa, sb = of(chain_a), of(chain_b)
    return any(sa[c] != sb[c] for c in sa.keys() & sb.keys())
