"""The examples the label confidence is fitted on: the true positives of annotated tracks.

A tracks table of annotated segments is condensed as condense would (its sign filter, its
inventory), the signs are matched to the truth by the evaluation's own matching (``radius_m``),
and each true positive is an example: its cues (:func:`signhunter.condense.label_confidence.
label_cues`) and whether its voted label is the truth sign's code. Arrays in, a table out; the
caller reads the files (``signhunter train label-confidence``, ``benchmarks.label_calibration``).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd

from signhunter.condense.config import CondenseConfig


def label_examples(
    tracks: pd.DataFrame,
    annotations: pd.DataFrame,
    config: CondenseConfig | None = None,
    radius_m: float = 15.0,
    truth_segments: Iterable[str] | None = None,
    truth_inventory: pd.DataFrame | None = None,
    source: str = "<tracks>",
) -> pd.DataFrame:
    """The true positives of ``tracks`` condensed with ``config``: the signs table's columns
    and ``right`` (the label is the truth's code). Only the segments of the truth are
    condensed (``truth_segments``, default those of ``annotations``)."""
    from signhunter.condense.stage import condense
    from signhunter.evaluate.config import EvaluateConfig
    from signhunter.evaluate.stage import evaluate

    covered = set(map(str, annotations["segment"]))
    if truth_segments is not None:
        covered |= set(map(str, truth_segments))
    tracks = tracks[tracks["segment"].astype(str).isin(covered)]
    signs = condense(tracks, config or CondenseConfig(), source=source).table
    matches = evaluate(
        signs,
        annotations,
        EvaluateConfig(radius_m=radius_m),
        truth_segments=sorted(covered),
        truth_inventory=truth_inventory,
    ).table
    tp = matches[matches["outcome"] == "TP"][["segment", "pred_sign_id", "label_match"]]
    tp = tp.assign(sign_id=tp["pred_sign_id"].astype(np.int64)).drop(columns="pred_sign_id")
    out = signs.merge(tp, on=["segment", "sign_id"], how="inner")
    return out.assign(right=out.pop("label_match").astype(bool))
