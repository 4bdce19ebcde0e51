"""benchmarks.inventory_calibration: the ellipse's constants, worked by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks.inventory_calibration import best_cut, best_unakin, choose_ellipse, gps_share
from signhunter.evaluate.inventory import CHI2_2

CHI = CHI2_2[90]  # -2 ln 0.1: a d^2 of CHI lies on the 90 % ellipse


def test_the_gps_share_is_the_mean_square_offset_per_axis():
    # ((1 + 1) / 2 + (9 + 1) / 2) / 2 = (1 + 5) / 2 = 3 m^2
    assert gps_share(pd.DataFrame({"gps_e": [1.0, 3.0], "gps_n": [1.0, -1.0]})) == 3.0


def test_the_ellipse_holds_the_gps_share_and_puts_the_most_worlds_in_the_band():
    # two worlds' unscaled d^2 at g = 1, in units of CHI: a = 1, 1, 1, 1, 4 and b = 2 x 5;
    # at g = 2 each d^2 is half (a larger GPS term), so a scale k at g = 1 is k / 2 at g = 2
    # and the coverage the same. Pooled and sorted: 1, 1, 1, 1, 2, 2, 2, 2, 2, 4 (x CHI).
    a, b = CHI * np.array([1.0, 1, 1, 1, 4]), CHI * np.full(5, 2.0)
    d2 = {1.0: [a, b], 2.0: [a / 2, b / 2]}
    chosen, rows = choose_ellipse(d2, share=4.0, targets=(0.3, 0.9), band=(0.75, 1.0))
    # target 0.3: the quantile at 9 x 0.3 = 2.7 of the ten is 1 CHI, k = 1 at g = 1 (k g^2 = 1)
    # and 0.5 at g = 2 (k g^2 = 2, nearer 4): a holds 4 of 5 (0.8), b none; one inside
    # target 0.9: at 8.1, 2 + 0.1 x (4 - 2) = 2.2 CHI: k = 1.1 at g = 2 (k g^2 = 4.4 against
    # 2.2 at g = 1); a 0.8, b 1.0: both inside
    assert [r["g"] for r in rows] == [2.0, 2.0]
    assert [r["k"] for r in rows] == pytest.approx([0.5, 1.1])
    assert [r["coverage"] for r in rows] == [[0.8, 0.0], [0.8, 1.0]]
    assert [r["inside"] for r in rows] == [1, 2]
    assert (chosen["target"], chosen["g"]) == (0.9, 2.0)
    # a share of 2 m^2 takes g = 1 at 0.9 (k g^2 = 2.2 against 4.4)
    chosen, _ = choose_ellipse(d2, share=2.0, targets=(0.9,), band=(0.75, 1.0))
    assert (chosen["g"], chosen["k"]) == (1.0, pytest.approx(2.2))


def test_worlds_inside_the_band_tie_to_the_target_nearest_0_9():
    # targets 0.5 (at 4.5: 2 CHI) and 0.9 (2.2 CHI) both put a (0.8) and b (1.0) inside
    a, b = CHI * np.array([1.0, 1, 1, 1, 4]), CHI * np.full(5, 2.0)
    chosen, rows = choose_ellipse({1.0: [a, b]}, share=1.0, targets=(0.5, 0.9), band=(0.75, 1.0))
    assert [r["inside"] for r in rows] == [2, 2]
    assert chosen["target"] == 0.9


def test_the_coverage_measured_anew_decides_where_given():
    # as above, but measured end to end target 0.9 puts b at 0.7, out of the band, while 0.5
    # keeps both inside: 0.5 is chosen; rescore sees each row's g and k
    a, b = CHI * np.array([1.0, 1, 1, 1, 4]), CHI * np.full(5, 2.0)
    seen = []

    def rescore(g, k):
        seen.append((g, round(k, 6)))
        return [0.8, 0.7] if k > 2.1 else [0.8, 1.0]

    chosen, rows = choose_ellipse(
        {1.0: [a, b]}, share=1.0, targets=(0.5, 0.9), band=(0.75, 1.0), rescore=rescore
    )
    assert seen == [(1.0, 2.0), (1.0, 2.2)]
    assert [r["inside"] for r in rows] == [2, 1]
    assert chosen["target"] == 0.5


def test_the_limits_of_labels_not_akin_tie_to_the_fewest_refusals():
    scores = {(0.0, 0.5): 0.90, (4.0, 1.0): 0.92, (6.0, 0.75): 0.91, (6.0, 1.0): 0.92}
    assert best_unakin(scores) == (6.0, 1.0)  # the widest radius of the best
    assert best_unakin({(0.0, 0.5): 0.92, (4.0, 0.75): 0.92}) == (0.0, 0.5)  # off wins a tie
    assert best_unakin({(4.0, 0.75): 0.92, (4.0, 1.0): 0.92}) == (4.0, 0.75)  # the lower share
    assert best_unakin({(0.0, 0.5): None, (4.0, 1.0): 0.5}) == (4.0, 1.0)


def test_a_checks_limit_ties_to_off_then_to_the_widest():
    assert best_cut({0.0: 0.80, 0.25: 0.85, 0.5: 0.83}) == 0.25
    assert best_cut({0.0: 0.85, 0.25: 0.85, 0.5: 0.85}) == 0.0  # off wins a tie
    assert best_cut({0.0: 0.80, 0.25: 0.85, 0.5: 0.85}) == 0.5  # then the widest
    assert best_cut({0.0: None, 0.25: 0.10}) == 0.25  # no score ranks last
    # a least share refuses fewer joins the lower it is
    assert best_cut({0.0: 0.80, 0.5: 0.85, 0.7: 0.85}, least=True) == 0.5
    assert best_cut({0.0: 0.85, 0.5: 0.85}, least=True) == 0.0
