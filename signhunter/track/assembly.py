"""Assembly-aware association: the signs of one post keep their order from frame to frame.

The signs of an assembly (two to four plates stacked on one post, a row of chevrons) share a
position up to GPS noise and often a class, so a pairwise cost, learned or geometric, cannot
tell them apart reliably: on the detector's true detections most identity switches are between
members of one post, each frame's Hungarian pairing swapping two of them. What does not change
from frame to frame is the layout: the plate that was above another stays above it, the chevron
left of another stays left of it.

So the tracker remembers, for every two tracks seen in one assembly of one frame, which way
they stood (:class:`LayoutMemory`), and after each frame's pairing it re-deals the tracks paired
inside one assembly of the current frame among that assembly's detections (:func:`repair`): of
the orderings whose every pair is still allowed (cost within the cutoff), the one that
contradicts the fewest remembered relations wins, the pairing's own cost breaking ties, and the
pairing is only changed when that strictly lowers the contradictions.

An assembly of a frame (:func:`frame_assemblies`) is a connected group of boxes that stand in a
column (x-ranges overlapping by 30 % of the narrower, centres under 2.5 heights apart) or in a
row (y-ranges overlapping by 30 % of the shorter, centres under 2.5 widths apart). Two members
stand in a column relation when their vertical offset, in heights, exceeds their horizontal one
in widths, else in a row relation. Boxes only: the cue survives the GPS noise that merges the
members' positions.
"""

from __future__ import annotations

import itertools
from collections import defaultdict

import numpy as np

OVERLAP = 0.3  # share of the narrower (shorter) box two members overlap by
REACH = 2.5  # how many heights (widths) apart two members' centres may be
MAX_MEMBERS = 6  # an assembly with more paired members is left as paired (6! orderings)


def in_column(box: np.ndarray) -> np.ndarray:
    """``(n, n)``: whether boxes i and j of one frame stand in one column (x-ranges overlapping
    by ``OVERLAP`` of the narrower, centres under ``REACH`` of the taller's heights apart);
    a box is in its own column."""
    x1, y1, x2, y2 = np.asarray(box, np.float64).reshape(-1, 4).T
    return _aligned(x1, x2, (y1 + y2) / 2, y2 - y1)


def in_row(box: np.ndarray) -> np.ndarray:
    """``(n, n)``: whether boxes i and j of one frame stand in one row (:func:`in_column`
    with the axes swapped)."""
    x1, y1, x2, y2 = np.asarray(box, np.float64).reshape(-1, 4).T
    return _aligned(y1, y2, (x1 + x2) / 2, x2 - x1)


def _aligned(lo, hi, centre, length) -> np.ndarray:
    overlap = np.minimum(hi[:, None], hi[None, :]) - np.maximum(lo[:, None], lo[None, :])
    width = hi - lo
    return (overlap >= OVERLAP * np.minimum(width[:, None], width[None, :])) & (
        np.abs(centre[:, None] - centre[None, :]) < REACH * np.maximum(length[:, None], length)
    )


def frame_assemblies(box: np.ndarray) -> np.ndarray:
    """A group label per box of one frame: boxes of one assembly share it (module docstring);
    a box on its own has a label of its own. Labels are 0.. in order of first box."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    if len(box) < 2:
        return np.arange(len(box))
    linked = csr_matrix(in_column(box) | in_row(box))
    return connected_components(linked, directed=False)[1]


def relation(box_a: np.ndarray, box_b: np.ndarray) -> tuple[int, int]:
    """How box a stands to box b: ``(axis, sign)``, axis 0 a column (sign +1: a above b), axis
    1 a row (sign +1: a left of b)."""
    ax1, ay1, ax2, ay2 = (float(v) for v in box_a)
    bx1, by1, bx2, by2 = (float(v) for v in box_b)
    dx = ((bx1 + bx2) - (ax1 + ax2)) / 2
    dy = ((by1 + by2) - (ay1 + ay2)) / 2
    w = max(ax2 - ax1, bx2 - bx1, 1e-9)
    h = max(ay2 - ay1, by2 - by1, 1e-9)
    if abs(dy) / h >= abs(dx) / w:
        return 0, 1 if dy > 0 else -1
    return 1, 1 if dx > 0 else -1


class LayoutMemory:
    """How often each two tracks stood each way in one assembly: ``(a, b) -> {(axis, sign):
    frames}`` with ``a < b``, the relation read as a's to b's."""

    def __init__(self):
        self._seen: dict[tuple[int, int], dict[tuple[int, int], int]] = defaultdict(dict)

    def record(self, track_ids, boxes, groups) -> None:
        """Note the relations of one frame: ``track_ids[i]`` at ``boxes[i]`` in ``groups[i]``."""
        for i, j in itertools.combinations(range(len(track_ids)), 2):
            if groups[i] != groups[j]:
                continue
            a, b, box_a, box_b = track_ids[i], track_ids[j], boxes[i], boxes[j]
            if a > b:
                a, b, box_a, box_b = b, a, box_b, box_a
            seen = self._seen[(int(a), int(b))]
            rel = relation(box_a, box_b)
            seen[rel] = seen.get(rel, 0) + 1

    def contradictions(self, track_ids, boxes) -> int:
        """Frames of memory that the placement ``track_ids[i]`` at ``boxes[i]`` contradicts:
        for each two tracks, the frames they stood any other way than they would now."""
        total = 0
        for i, j in itertools.combinations(range(len(track_ids)), 2):
            a, b, box_a, box_b = track_ids[i], track_ids[j], boxes[i], boxes[j]
            if a > b:
                a, b, box_a, box_b = b, a, box_b, box_a
            seen = self._seen.get((int(a), int(b)))
            if seen:
                now = relation(box_a, box_b)
                total += sum(n for rel, n in seen.items() if rel != now)
        return total

    def stances(self) -> dict[int, dict[int, tuple[int, int]]]:
        """``track -> {other track -> (axis, sign)}``: how each track stood to each track it
        was seen with in one assembly, the relation it took in most frames."""
        out: dict[int, dict[int, tuple[int, int]]] = defaultdict(dict)
        for (a, b), seen in self._seen.items():
            (axis, sign), _ = max(seen.items(), key=lambda kv: (kv[1], kv[0]))
            out[a][b] = (axis, sign)
            out[b][a] = (axis, -sign)
        return out


def repair(
    rows: np.ndarray,
    cols: np.ndarray,
    cost: np.ndarray,
    cutoff: float,
    track_of_row,
    boxes: np.ndarray,
    groups: np.ndarray,
    memory: LayoutMemory,
) -> np.ndarray:
    """The pairing's columns re-dealt within each assembly (module docstring): ``rows[k]`` (a
    live track, ``track_of_row(r)`` its id) keeps its place and gets ``out[k]`` instead of
    ``cols[k]``. ``boxes``/``groups``: the current frame's detections and their assemblies."""
    out = np.asarray(cols).copy()
    by_group = defaultdict(list)
    for k, c in enumerate(out):
        by_group[int(groups[c])].append(k)
    for members in by_group.values():
        if not 2 <= len(members) <= MAX_MEMBERS:
            continue
        tracks = [track_of_row(int(rows[k])) for k in members]
        dets = [int(out[k]) for k in members]
        best_key, best = None, None
        for perm in itertools.permutations(dets):
            pair_cost = [cost[rows[k], c] for k, c in zip(members, perm, strict=True)]
            if max(pair_cost) > cutoff:
                continue
            key = (memory.contradictions(tracks, boxes[list(perm)]), float(sum(pair_cost)))
            if best_key is None or key < best_key:
                best_key, best = key, perm
        if best is None:
            continue
        current = memory.contradictions(tracks, boxes[dets])
        if best_key[0] < current:
            for k, c in zip(members, best, strict=True):
                out[k] = c
    return out
