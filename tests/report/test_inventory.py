"""The report's inventory section."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from signhunter.report.inventory import CHI2_90, ellipse_axes_m, inventory_section


def test_ellipse_axes_of_a_diagonal_covariance():
    # cov diag(4, 1): the 90 % semi-axes are sqrt(4.605 x 4) and sqrt(4.605 x 1)
    major, minor = ellipse_axes_m(4.0, 0.0, 1.0)
    assert major == pytest.approx(math.sqrt(CHI2_90 * 4)) and minor == pytest.approx(
        math.sqrt(CHI2_90)
    )


def test_the_section_lists_the_signs_and_the_figures():
    signs = pd.DataFrame(
        {
            "segment": ["s"],
            "sign_id": [3],
            "label": ["R1-1"],
            "label_score": [0.75],
            "label_runner_up": ["W1-1"],
            "label_runner_up_score": [0.25],
            "label_confidence": [0.625],
            "side": ["left"],
            "facing_deg": [180.0],
            "cov_ee_m2": [4.0],
            "cov_en_m2": [0.0],
            "cov_nn_m2": [1.0],
            "post_id": [0],
            "slot": [1],
        }
    )
    html = inventory_section(signs, {"side_accuracy": 0.96, "ellipse_coverage_90": None})
    assert "<h2>Inventory</h2>" in html and "Side correct" in html and "0.960" in html
    assert "<td>0.75</td><td>0.62</td><td>W1-1 0.25</td>" in html  # vote, how sure, runner-up
    assert "W1-1 0.25" in html and "180°" in html and "4.3 × 2.1" in html and "0 / 1" in html
    assert "90 % ellipse</th><td>" not in html  # a null figure is left out
    assert inventory_section(signs.drop(columns=["side"]), None) == ""
