"""benchmarks.sign_filters: its folds and its F1, worked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.sign_filters import f1, folds_of


def test_by_world_folds_hold_out_each_world_whole():
    folds = folds_of([0, 0, 1, 2, 2, 2], n_folds=6, by_world=True, seed=0)
    assert [f.tolist() for f in folds] == [[0, 1], [2], [3, 4, 5]]


def test_dealt_folds_cover_every_segment_once():
    folds = folds_of([0] * 7, n_folds=3, by_world=False, seed=1)
    assert [len(f) for f in folds] == [3, 2, 2]  # 7 segments: 3 + 2 + 2
    assert sorted(np.concatenate(folds).tolist()) == list(range(7))
    assert [f.tolist() for f in folds] == [f.tolist() for f in folds_of([0] * 7, 3, False, 1)]


def test_f1_is_twice_the_hits_over_hits_and_errors():
    assert f1(728, 94, 113) == pytest.approx(2 * 728 / (2 * 728 + 94 + 113))
    assert f1(0, 0, 0) == 0.0
