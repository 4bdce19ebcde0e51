"""benchmarks.road_models: the pooled figures, worked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.road_models import pooled


def test_pooled_side_accuracy_and_facing_errors_over_worlds():
    # 9 of 10 and 10 of 10 sides right: 19 / 20; facing errors 1, 2, 3 and 4 degrees: median
    # 2.5, 90th percentile 3 + 0.7 x (4 - 3) = 3.7 (linear interpolation at 0.9 x 3 = 2.7)
    per = {"a": (10, 9, np.array([1.0, 2.0, 3.0])), "b": (10, 10, np.array([4.0]))}
    acc, median, p90 = pooled(per)
    assert acc == pytest.approx(19 / 20)
    assert median == pytest.approx(2.5)
    assert p90 == pytest.approx(3.7)


def test_a_world_without_true_positives_pools_to_nan():
    acc, median, p90 = pooled({"a": (0, 0, np.zeros(0))})
    assert np.isnan(acc) and np.isnan(median) and np.isnan(p90)
