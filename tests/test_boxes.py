"""The one IoU: values worked by hand, empty and inverted boxes."""

from __future__ import annotations

import numpy as np

from signhunter.boxes import box_iou


def test_iou_by_hand():
    a = np.array([[0.0, 0.0, 10.0, 10.0]])
    b = np.array([[5.0, 0.0, 15.0, 10.0], [0.0, 0.0, 10.0, 10.0], [20.0, 20.0, 30.0, 30.0]])
    # half overlap: 50 / (100 + 100 - 50); itself: 1; apart: 0
    np.testing.assert_allclose(box_iou(a, b), [[50 / 150, 1.0, 0.0]])


def test_empty_and_inverted_boxes_overlap_nothing():
    a = np.array([[5.0, 5.0, 5.0, 5.0], [10.0, 10.0, 0.0, 0.0]])  # a point; an inverted box
    assert (box_iou(a, a) == 0).all() and box_iou(a, np.zeros((0, 4))).shape == (2, 0)
