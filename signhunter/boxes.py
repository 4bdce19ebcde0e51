"""Box overlap, the one IoU of every stage: torchvision's ``box_iou`` over numpy arrays.

Boxes are ``x1, y1, x2, y2`` pixel edges (x2/y2 exclusive). A box with a negative width or
height is taken as empty, and a pair whose union is empty has IoU 0 (never NaN).
"""

from __future__ import annotations

import numpy as np


def box_iou(a, b) -> np.ndarray:
    """(n, m) float64 IoU of boxes ``a`` (n, 4) and ``b`` (m, 4)."""
    import torch
    from torchvision.ops import box_iou as tv_box_iou

    a = np.asarray(a, dtype=np.float64).reshape(-1, 4).copy()
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4).copy()
    for x in (a, b):  # an inverted box is empty, not a box of positive area
        x[:, 2] = np.maximum(x[:, 2], x[:, 0])
        x[:, 3] = np.maximum(x[:, 3], x[:, 1])
    if not len(a) or not len(b):
        return np.zeros((len(a), len(b)))
    iou = tv_box_iou(torch.from_numpy(a), torch.from_numpy(b)).numpy()
    return np.nan_to_num(iou, nan=0.0)
