"""The shared one-to-one assignment with a cutoff."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import linear_sum_assignment

from signhunter.assignment import assign, greedy_pairs


def test_cost_over_cutoff_is_never_paired():
    cost = np.array([[0.1, 0.9], [0.8, 0.75]])
    rows, cols = assign(cost, 0.7)
    assert list(zip(rows, cols, strict=True)) == [(0, 0)]


def test_most_pairs_before_least_cost():
    # Pairing (0,0) alone costs 0.1 in total; (0,1)+(1,0) costs 0.6 + 0.6 but pairs two:
    # the rule prefers more pairs within the cutoff.
    cost = np.array([[0.1, 0.6], [0.6, np.nan]])
    rows, cols = assign(cost, 0.7)
    assert list(zip(rows, cols, strict=True)) == [(0, 1), (1, 0)]
    assert cost[rows, cols].sum() == pytest.approx(0.6 + 0.6)


def test_post_hoc_split_would_lose_a_pair():
    # The unconstrained optimum is (0,0)+(1,1) = 0 + 1.1 < 0.6 + 0.6; a split then drops (1,1).
    # Forbidding first gives (0,1)=0.6 and (1,0)=0.6: two pairs.
    cost = np.array([[0.0, 0.6], [0.6, 1.1]])
    r, c = linear_sum_assignment(cost)
    assert int((cost[r, c] <= 0.7).sum()) == 1
    rows, cols = assign(cost, 0.7)
    assert len(rows) == 2


@pytest.mark.parametrize("shape", [(0, 0), (0, 3), (3, 0)])
def test_empty(shape):
    rows, cols = assign(np.zeros(shape), 1.0)
    assert rows.size == cols.size == 0


def test_negative_costs_are_fine():
    rows, cols = assign(np.array([[-5.0, -1.0], [-1.0, -5.0]]), 0.0)
    assert list(zip(rows, cols, strict=True)) == [(0, 0), (1, 1)]


@settings(max_examples=100, deadline=None)
@given(
    arrays(np.float64, st.tuples(st.integers(1, 5), st.integers(1, 5)), elements=st.floats(0, 2))
)
def test_matches_brute_force(cost):
    cutoff = 1.0
    rows, cols = assign(cost, cutoff)
    assert len(set(rows)) == len(rows) and len(set(cols)) == len(cols)
    assert (cost[rows, cols] <= cutoff).all()
    # brute force over all partial matchings of allowed pairs: (most pairs, least cost)
    n, m = cost.shape
    best = (0, 0.0)

    def search(i, used, count, total):
        nonlocal best
        if i == n:
            if count > best[0] or (count == best[0] and total < best[1] - 1e-12):
                best = (count, total)
            return
        search(i + 1, used, count, total)
        for j in range(m):
            if j not in used and cost[i, j] <= cutoff:
                search(i + 1, used | {j}, count + 1, total + cost[i, j])

    search(0, frozenset(), 0, 0.0)
    assert len(rows) == best[0]
    assert cost[rows, cols].sum() == pytest.approx(best[1], abs=1e-9)


def test_greedy_pairs_let_the_earlier_row_choose():
    # row 0 takes column 0 (0.9), so row 1, whose only good column was 0, gets column 1 only
    # if it scores at least the minimum; the optimal pairing would have swapped them
    score = [[0.9, 0.8], [0.85, 0.1]]
    assert greedy_pairs(score, 0.5) == [(0, 0)]
    assert greedy_pairs(score, 0.1) == [(0, 0), (1, 1)]
    assert greedy_pairs(np.zeros((2, 0)), 0.0) == []
    assert greedy_pairs(np.zeros((0, 3)), 0.0) == []
    # minus a distance: nearest first, within a radius of 15 (-15 as the minimum)
    dist = np.array([[3.0, 20.0], [4.0, 14.0]])
    assert greedy_pairs(-dist, -15.0) == [(0, 0), (1, 1)]
