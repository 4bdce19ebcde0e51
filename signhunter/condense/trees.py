"""Gradient-boosted regression trees for a binary label (logistic loss), in NumPy.

Algorithms only: arrays in, arrays out. Each round fits one tree to the loss's gradient
``g = p - y`` and Hessian ``h = p (1 - p)`` at the current margin (Newton boosting): a leaf
holding rows ``L`` predicts ``-sum(g_L) / (sum(h_L) + l2)``, shrunk by the learning rate, and a
split of a leaf into ``L`` and ``R`` gains ``G_L^2 / (H_L + l2) + G_R^2 / (H_R + l2) - G^2 / (H +
l2)`` (halved; the constant does not change which split wins). A tree grows best-first: the
leaf whose best split gains most is split next, until it has ``max_leaves`` leaves or no
split of positive gain leaves ``min_leaf`` rows on each side. A threshold lies halfway between
two neighbouring distinct values of the feature; a row goes left when its value is at most the
threshold. Ties between splits go to the lower feature index, then the lower threshold, so the
result is a function of the data alone (no random state).

The caller replaces a missing value before fitting and predicting (the confidence model uses
the training mean, as its logistic model does).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BoostingParams:
    """``n_trees`` rounds of ``learning_rate``; each tree at most ``max_leaves`` leaves of at
    least ``min_leaf`` rows; ``l2`` the ridge on the leaf values."""

    n_trees: int = 300
    learning_rate: float = 0.02
    max_leaves: int = 8
    min_leaf: int = 30
    l2: float = 1.0

    def __post_init__(self) -> None:
        def integer(v) -> bool:
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

        checks = (
            ("n_trees", integer(self.n_trees) and self.n_trees >= 1, "an integer >= 1"),
            ("learning_rate", 0.0 < self.learning_rate <= 1.0, "in (0, 1]"),
            ("max_leaves", integer(self.max_leaves) and self.max_leaves >= 2, "an integer >= 2"),
            ("min_leaf", integer(self.min_leaf) and self.min_leaf >= 1, "an integer >= 1"),
            ("l2", self.l2 >= 0.0, ">= 0"),
        )
        for name, ok, expected in checks:
            if not ok:
                raise ValueError(f"boosting {name} must be {expected}, got {getattr(self, name)!r}")


@dataclass(frozen=True, eq=False)
class Tree:
    """Nodes in arrays: ``feature`` (-1 at a leaf), ``threshold``, ``left``, ``right`` (child
    node indices; -1 at a leaf) and ``value`` (a leaf's margin, already shrunk; 0 elsewhere).
    Node 0 is the root. Compared by identity (its arrays); :meth:`to_dict` compares by value."""

    feature: np.ndarray
    threshold: np.ndarray
    left: np.ndarray
    right: np.ndarray
    value: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.feature)
        if n == 0:
            raise ValueError("a tree needs at least one node")
        for name in ("threshold", "left", "right", "value"):
            if len(getattr(self, name)) != n:
                raise ValueError(
                    f"tree: {name} has {len(getattr(self, name))} entries, expected {n}"
                )
        inner = np.flatnonzero(self.feature >= 0)
        kids = np.concatenate([self.left[inner], self.right[inner]])
        parents = np.concatenate([inner, inner])
        if sorted(kids.tolist()) != list(range(1, n)) or (kids <= parents).any():
            raise ValueError("tree: every node but the root must be the child of one earlier node")
        if not (np.isfinite(self.value).all() and np.isfinite(self.threshold[inner]).all()):
            raise ValueError("tree: a value or threshold is not finite")

    def margin(self, x: np.ndarray) -> np.ndarray:
        """Each row's leaf value (``x``: rows by features, no NaN)."""
        node = np.zeros(len(x), dtype=np.int64)
        rows = np.arange(len(x))
        while True:
            f = self.feature[node]
            inner = f >= 0
            if not inner.any():
                return self.value[node]
            go_left = x[rows[inner], f[inner]] <= self.threshold[node[inner]]
            node[inner] = np.where(go_left, self.left[node[inner]], self.right[node[inner]])

    def to_dict(self) -> dict:
        return {
            "feature": self.feature.tolist(),
            "threshold": self.threshold.tolist(),
            "left": self.left.tolist(),
            "right": self.right.tolist(),
            "value": self.value.tolist(),
        }

    @classmethod
    def from_dict(cls, doc: dict) -> Tree:
        return cls(
            feature=np.asarray(doc["feature"], dtype=np.int64),
            threshold=np.asarray(doc["threshold"], dtype=np.float64),
            left=np.asarray(doc["left"], dtype=np.int64),
            right=np.asarray(doc["right"], dtype=np.int64),
            value=np.asarray(doc["value"], dtype=np.float64),
        )


def fit_boosted(
    x: np.ndarray, y: np.ndarray, params: BoostingParams | None = None
) -> tuple[float, list[Tree]]:
    """``(base_margin, trees)`` for rows ``x`` (no NaN) and labels ``y`` (0 or 1): the
    probability of a row is ``sigmoid(base_margin + sum(tree.margin(x)))``. The base margin is
    the log-odds of the labels' mean."""
    params = params or BoostingParams()
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 2 or len(x) != len(y):
        raise ValueError(
            f"expected rows by features and one label per row, got {x.shape} and {y.shape}"
        )
    if np.isnan(x).any():
        raise ValueError("a value is missing (NaN): replace it before fitting")
    if not np.isin(y, (0.0, 1.0)).all():
        raise ValueError("every label must be 0 or 1")
    rate = float(np.clip(y.mean(), 1e-6, 1 - 1e-6))
    base = float(np.log(rate / (1 - rate)))
    order = np.argsort(x, axis=0, kind="stable")  # once: every node reuses it
    margin = np.full(len(y), base)
    trees = []
    for _ in range(params.n_trees):
        p = 1.0 / (1.0 + np.exp(-margin))
        tree = _grow(x, order, p - y, p * (1 - p), params)
        margin += tree.margin(x)
        trees.append(tree)
    return base, trees


def boosted_margin(base: float, trees: list[Tree], x: np.ndarray) -> np.ndarray:
    """``base + sum of every tree's margin`` per row of ``x``."""
    out = np.full(len(x), float(base))
    for tree in trees:
        out += tree.margin(x)
    return out


def _grow(x, order, g, h, params: BoostingParams) -> Tree:
    """One tree, best-first (module docstring)."""
    n = len(g)
    member = np.zeros(n, dtype=np.int64)  # the node each row sits in
    nodes = [[-1, 0.0, -1, -1, _leaf(g.sum(), h.sum(), params)]]
    heap: list = []
    split = _best_split(x, order, g, h, member == 0, params)
    if split is not None:
        heapq.heappush(heap, (-split[0], 0, 0, split))
    leaves = 1
    while heap and leaves < params.max_leaves:
        _, _, node, (_, f, thr) = heapq.heappop(heap)
        rows = member == node
        for side, mask in ((2, rows & (x[:, f] <= thr)), (3, rows & (x[:, f] > thr))):
            child = len(nodes)
            nodes.append([-1, 0.0, -1, -1, _leaf(g[mask].sum(), h[mask].sum(), params)])
            nodes[node][side] = child
            member[mask] = child
            s = _best_split(x, order, g, h, mask, params)
            if s is not None:
                heapq.heappush(heap, (-s[0], child, child, s))
        nodes[node][0], nodes[node][1], nodes[node][4] = f, thr, 0.0
        leaves += 1
    a = np.array(nodes, dtype=object)
    return Tree(
        feature=a[:, 0].astype(np.int64),
        threshold=a[:, 1].astype(np.float64),
        left=a[:, 2].astype(np.int64),
        right=a[:, 3].astype(np.int64),
        value=a[:, 4].astype(np.float64),
    )


def _leaf(g_sum: float, h_sum: float, params: BoostingParams) -> float:
    return _short(-params.learning_rate * g_sum / (h_sum + params.l2 + 1e-12))


def _short(v: float) -> float:
    """``v`` to 9 significant digits: the file stays short and reads back to the same model."""
    return float(f"{v:.9g}")


def _best_split(x, order, g, h, mask, params: BoostingParams):
    """``(gain, feature, threshold)`` of the rows in ``mask``, or None."""
    n_node = int(mask.sum())
    if n_node < 2 * params.min_leaf:
        return None
    lam = params.l2 + 1e-12  # rows already certain (h = 0) with l2 = 0 still divide
    g_all, h_all = g[mask].sum(), h[mask].sum()
    parent = g_all**2 / (h_all + lam)
    best = None
    lo, hi = params.min_leaf, n_node - params.min_leaf  # left sizes allowed: lo..hi
    for f in range(x.shape[1]):
        idx = order[:, f][mask[order[:, f]]]
        v = x[idx, f]
        gl, hl = np.cumsum(g[idx])[:-1], np.cumsum(h[idx])[:-1]
        size = np.arange(1, n_node)
        ok = (size >= lo) & (size <= hi) & (v[1:] > v[:-1])
        if not ok.any():
            continue
        gain = gl**2 / (hl + lam) + (g_all - gl) ** 2 / (h_all - hl + lam) - parent
        gain = np.where(ok, gain, -np.inf)
        k = int(np.argmax(gain))  # the first of equal gains: the lower threshold
        if gain[k] > 1e-12 and (best is None or gain[k] > best[0] + 1e-12):
            mid = (v[k] + v[k + 1]) / 2
            short = _short(mid)
            best = (float(gain[k]), f, short if v[k] <= short < v[k + 1] else float(mid))
    return best
