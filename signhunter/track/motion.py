"""The image's own motion between two frames, read off the boxes, and the overlap it predicts.

A camera on a car pitches and yaws from frame to frame (braking, the road's surface, a car
rocking while it stands at a stop line), and at one frame a second that moves every box of a
frame by the same tens of pixels. The signs of an assembly (two speed-limit plates stacked on
a post, three chevrons in a row) stand a box or two apart and look alike, so after such a jolt
each box lies nearer its neighbour's last box than its own, and neither a learned cost nor the
plates' order on the post (:mod:`signhunter.track.assembly`) can always tell which is which:
on the detector's true detections most of the identity switches left were of this kind, at
slow speed and standing.

What survives the jolt is that every box moved alike. :func:`frame_shift` finds the
translation of one frame's boxes onto the next frame's that the most boxes agree on (a vote
over every pair's displacement, the translation that takes the most boxes onto a box of the
other frame with IoU >= ``MATCH_IOU``: a RANSAC over translations, exhaustive as the boxes are
few), and :func:`compensated_overlap` the IoU of each earlier box moved by that translation
with each current box. The ``track`` stage lowers a pair's cost by ``motion_weight`` times that
overlap (``TrackConfig.motion_weight``), so that of two alike plates the one where the
compensated box lands is favoured (a lone tail the tracker's cost is confidently wrong about
is not overturned; :func:`with_motion`). While the car drives on, near boxes grow and drift
apart, no one translation carries many of them, and a frame whose best translation carries
fewer than ``TrackConfig.motion_support`` boxes is left as it was.

Boxes only, no pixels: it holds for every tracker, and two frames of boxes are all it reads.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from signhunter.boxes import box_iou

MATCH_IOU = 0.5  # an earlier box moved by the translation "lands" on a current box at this IoU
CHUNK = 1 << 18  # most (candidate, earlier box, current box) overlaps held at once


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of boxes ``a`` (..., n, 4) with ``b`` (m, 4): (..., n, m), through the project's
    one IoU (:func:`signhunter.boxes.box_iou`) on the boxes of ``a`` laid end to end."""
    return box_iou(a.reshape(-1, 4), b).reshape(*a.shape[:-1], len(b))


def _centres(box: np.ndarray) -> np.ndarray:
    return np.stack([(box[:, 0] + box[:, 2]) / 2, (box[:, 1] + box[:, 3]) / 2], axis=1)


def _moved(box: np.ndarray, shift) -> np.ndarray:
    dx, dy = shift
    return box + np.array([dx, dy, dx, dy], np.float64)


def frame_shift(before: np.ndarray, after: np.ndarray) -> tuple[tuple[float, float], int]:
    """``((dx, dy), support)``: the translation in pixels of the boxes ``before`` (n, 4) onto
    ``after`` (m, 4) that the most boxes agree on, and how many boxes it carries.

    Each pair's centre displacement is a candidate; a candidate's support is the number of
    boxes it takes onto a box of ``after`` with IoU >= ``MATCH_IOU``: the fewer of the earlier
    boxes that land and the current boxes landed on (a bound on a one-to-one count that is
    exact unless boxes of one frame overlap each other by that much). The candidate of most
    support wins; among equals, the one whose landings overlap most (sum of each landing box's
    best IoU), then the smallest (a jolt is small), then the earliest. The translation
    returned is the mean displacement of the winner's landings (each earlier box to the
    current box it overlaps most). The tracker's cost plays no part: where alike boxes
    confuse it, it must not pick the translation. No boxes: ``((0, 0), 0)``.
    """
    a = np.asarray(before, np.float64).reshape(-1, 4)
    b = np.asarray(after, np.float64).reshape(-1, 4)
    if not len(a) or not len(b):
        return (0.0, 0.0), 0
    ca, cb = _centres(a), _centres(b)
    cand = (cb[None, :, :] - ca[:, None, :]).reshape(-1, 2)  # (n * m, 2) translations
    # candidates a chunk at a time, so a crowded frame's (H, n, m) overlaps stay small
    step = max(1, CHUNK // (len(a) * len(b)))
    best_key, best = None, None
    for start in range(0, len(cand), step):
        part = cand[start : start + step]
        iou = _iou(a[None, :, :] + np.concatenate([part, part], axis=1)[:, None, :], b)
        land = iou >= MATCH_IOU
        support = np.minimum(land.any(axis=2).sum(axis=1), land.any(axis=1).sum(axis=1))
        best_iou = iou.max(axis=2)  # (h, n)
        overlap = np.where(best_iou >= MATCH_IOU, best_iou, 0.0).sum(axis=1)
        size = np.hypot(part[:, 0], part[:, 1])
        h = int(np.lexsort((size, -overlap, -support))[0])  # stable: the earliest among equals
        key = (-int(support[h]), -float(overlap[h]), float(size[h]))
        if best_key is None or key < best_key:
            best_key, best = key, iou[h]
    if best_key[0] == 0:
        return (0.0, 0.0), 0
    rows = np.flatnonzero(best.max(axis=1) >= MATCH_IOU)
    shift = (cb[best[rows].argmax(axis=1)] - ca[rows]).mean(axis=0)
    return (float(shift[0]), float(shift[1])), -best_key[0]


def compensated_overlap(
    tails: np.ndarray, before: np.ndarray, after: np.ndarray, min_support: int
) -> np.ndarray:
    """(n, m) IoU of each box of ``tails`` (n, 4; boxes of the frame ``before`` holds all of)
    moved by the :func:`frame_shift` of ``before`` onto ``after`` (m, 4), with each box of
    ``after``; all zeros when that translation carries fewer than ``min_support`` boxes."""
    t = np.asarray(tails, np.float64).reshape(-1, 4)
    b = np.asarray(after, np.float64).reshape(-1, 4)
    shift, support = frame_shift(before, b)
    if support < max(min_support, 1):
        return np.zeros((len(t), len(b)))
    return _iou(_moved(t, shift), b)


def with_motion(
    cost: np.ndarray,
    tail_boxes: np.ndarray,
    tail_frames: np.ndarray,
    boxes: np.ndarray,
    frame_boxes: Callable[[int], np.ndarray],
    weight: float,
    min_support: int,
) -> np.ndarray:
    """``cost`` (tails x current detections ``boxes``) lowered by ``weight`` times each pair's
    compensated overlap, never under 0. (The floor can tie a landing pair with a wrong pair of
    low cost that its moved box grazes; without it data/val lost a switch, IDF1 0.881 ->
    0.879, so it stays.) Where two alike plates confuse the tracker's own cost (on data/val2
    the wrong plate at 0.01, the right one at 0.97, after one plate was missed and the image
    jolted), the pairing of least total cost is then the one whose moved boxes land on their boxes
    (0.07 + 0.07 against 0.01 + 0.97); a lone tail confidently wrong is not overturned.

    Tails seen in different frames moved differently, so each tail frame's translation onto
    the current frame is found from all of that frame's boxes (``frame_boxes(frame)``): the
    more boxes vote, the fewer alike plates can fake it."""
    cost = np.asarray(cost, np.float64)
    if weight <= 0 or not cost.size:
        return cost
    tail_frames = np.asarray(tail_frames)
    overlap = np.zeros_like(cost)
    for f in np.unique(tail_frames):
        rows = np.flatnonzero(tail_frames == f)
        overlap[rows] = compensated_overlap(
            tail_boxes[rows], frame_boxes(int(f)), boxes, min_support
        )
    return np.maximum(cost - weight * overlap, 0.0)
