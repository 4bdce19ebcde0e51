"""The report's inventory section: the per-sign inventory fields and how well they scored.

Shown only where the signs table has the fields (condense.md, "Inventory fields"): the
evaluation's inventory figures (evaluate.md, "Inventory") when ``metrics.json`` has them, then
the first :data:`MAX_ROWS` signs (segment, first frame order) with their label vote, how sure
the label is (``label_confidence``), side,
facing, 90 % ellipse axes and post.
"""

from __future__ import annotations

import math
from html import escape

import numpy as np
import pandas as pd

MAX_ROWS = 50
CHI2_90 = -2.0 * math.log(0.1)
FIGURES = (  # (key, name, digits)
    ("label_confidence_mean", "Mean label confidence (against the label accuracy)", 3),
    ("label_confidence_brier", "Label confidence Brier score", 3),
    ("side_accuracy", "Side correct", 3),
    ("facing_error_median_deg", "Median facing error (deg)", 1),
    ("ellipse_coverage_50", "Truth inside the 50 % ellipse", 3),
    ("ellipse_coverage_90", "Truth inside the 90 % ellipse", 3),
    ("post_grouping_accuracy", "Post grouping correct", 3),
    ("post_pair_recall", "Post pairs found", 3),
    ("post_pair_precision", "Post pairs right", 3),
)
FIELDS = ("side", "facing_deg", "cov_ee_m2", "cov_en_m2", "cov_nn_m2", "post_id", "slot")


def ellipse_axes_m(ee: float, en: float, nn: float, d2: float = CHI2_90) -> tuple[float, float]:
    """Semi-axes (major, minor) in metres of the ellipse ``delta^T cov^-1 delta <= d2``."""
    vals = np.linalg.eigvalsh(np.array([[ee, en], [en, nn]], dtype=np.float64))
    vals = np.clip(vals, 0.0, None)
    return float(math.sqrt(d2 * vals[1])), float(math.sqrt(d2 * vals[0]))


def _num(v, digits: int) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{float(v):.{digits}f}"


def inventory_section(signs: pd.DataFrame, metrics: dict | None) -> str:
    """The section's HTML ("" when the signs have no inventory fields)."""
    if not set(FIELDS) <= set(signs.columns):
        return ""
    parts = ["<h2>Inventory</h2>"]
    if metrics:
        rows = "".join(
            f"<tr><th>{name}</th><td>{_num(metrics.get(key), d)}</td></tr>"
            for key, name, d in FIGURES
            if metrics.get(key) is not None
        )
        if rows:
            parts.append(f'<table class="inventory-figures"><tbody>{rows}</tbody></table>')
    head = "".join(
        f"<th>{h}</th>"
        for h in (
            "segment",
            "sign",
            "label",
            "vote",
            "label sure",
            "runner-up",
            "side",
            "facing",
            "90 % ellipse (m)",
            "post / slot",
        )
    )
    body = []
    for r in signs.head(MAX_ROWS).itertuples(index=False):
        major, minor = ellipse_axes_m(r.cov_ee_m2, r.cov_en_m2, r.cov_nn_m2)
        runner = getattr(r, "label_runner_up", None)
        runner_text = (
            "—"
            if runner is None or pd.isna(runner)
            else (f"{escape(str(runner))} {_num(getattr(r, 'label_runner_up_score', None), 2)}")
        )
        body.append(
            f"<tr><td>{escape(str(r.segment))}</td><td>{int(r.sign_id)}</td>"
            f"<td>{escape(str(r.label))}</td><td>{_num(getattr(r, 'label_score', None), 2)}</td>"
            f"<td>{_num(getattr(r, 'label_confidence', None), 2)}</td><td>{runner_text}</td>"
            f"<td>{escape(str(r.side))}</td>"
            f"<td>{_num(r.facing_deg, 0)}°</td><td>{major:.1f} × {minor:.1f}</td>"
            f"<td>{int(r.post_id)} / {int(r.slot)}</td></tr>"
        )
    more = len(signs) - MAX_ROWS
    note = (
        f'<p class="meta">… and {more:,} more signs (all in the signs table).</p>'
        if more > 0
        else ""
    )
    parts.append(
        f'<table class="inventory"><thead><tr>{head}</tr></thead><tbody>{"".join(body)}'
        f"</tbody></table>{note}"
    )
    return "\n".join(parts)
