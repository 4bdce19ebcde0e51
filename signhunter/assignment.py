"""One-to-one assignment with a cutoff, shared by the tracker and the evaluation.

The cutoff is data, not a post-processing step: a cost over the cutoff (or NaN) means "do not
pair". Among all one-to-one pairings that use only allowed pairs, :func:`assign` returns one with
the most pairs and, among those, the least total cost.

Why not the paper's literal recipe (Hungarian on all costs, then split pairs over 0.7)? Splitting
after the fact can throw away a good pair that the solver traded for a forced bad one; forbidding
the bad pairs first never pairs fewer allowed detections and gives the same answer whenever the
unconstrained optimum uses only allowed pairs. The same rule is the one the evaluation needs
("the most pairs within the radius, then the least total distance").
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def assign(cost, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(rows, cols)``: one-to-one on ``cost``, entries over ``cutoff`` forbidden.

    ``cost``: an (n, m) array of finite costs or NaN (NaN and values > cutoff are forbidden);
    n or m may be zero. Returns two int arrays of equal length, sorted by row.
    """
    cost = np.asarray(cost, dtype=np.float64)
    if cost.ndim != 2:
        raise ValueError(f"cost must be a 2-D array, got shape {cost.shape}")
    empty = np.zeros(0, dtype=np.int64)
    if cost.size == 0:
        return empty, empty.copy()
    allowed = np.isfinite(cost) & (cost <= cutoff)
    if not allowed.any():
        return empty, empty.copy()
    # A forbidden pair costs more than any set of allowed pairs can, so the solver first
    # minimises the number of forbidden pairs it is forced into (= maximises allowed pairs),
    # then the total cost of the allowed ones. Shift costs to be >= 0 so the bound holds.
    work = np.where(allowed, cost, 0.0)
    low = work[allowed].min()
    work = np.where(allowed, work - low, 0.0)
    big = (work[allowed].max() + 1.0) * (min(cost.shape) + 1)
    work = np.where(allowed, work, big)
    rows, cols = linear_sum_assignment(work)
    keep = allowed[rows, cols]
    return rows[keep].astype(np.int64), cols[keep].astype(np.int64)


def greedy_pairs(score, minimum: float) -> list[tuple[int, int]]:
    """Greedy one-to-one pairing: each row in order takes the unused column of its highest
    ``score``, if that score is at least ``minimum``. ``[(row, col), ...]``.

    The rule of COCO's matching (rows = detections by confidence, score = IoU) and of the
    sign-confidence labels (rows = signs by strength, score = minus the distance). Unlike
    :func:`assign` an early row never yields a column to a later one: the order is the point.
    """
    score = np.asarray(score, dtype=np.float64)
    used = np.zeros(score.shape[1] if score.ndim == 2 else 0, dtype=bool)
    pairs = []
    if not used.size:
        return pairs
    for i, row in enumerate(score):
        cand = np.where(used, -np.inf, row)
        j = int(np.argmax(cand))
        if cand[j] >= minimum:
            used[j] = True
            pairs.append((i, j))
    return pairs
