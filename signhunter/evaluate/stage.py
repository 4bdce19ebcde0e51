"""The evaluate stage: predicted ``signs`` and truth ``annotations`` in; metrics and matches out."""

from __future__ import annotations

from collections.abc import Iterable

import pandas as pd

from signhunter.evaluate.config import EvaluateConfig
from signhunter.evaluate.inventory import add_inventory_columns
from signhunter.evaluate.matching import match_signs
from signhunter.evaluate.metrics import compute_metrics, summarize
from signhunter.evaluate.truth import truth_signs
from signhunter.metadata import evaluate_metadata
from signhunter.stages import StageResult
from signhunter.tables import SIGNS, to_arrow, to_pandas


def evaluate(
    signs: pd.DataFrame,
    annotations: pd.DataFrame,
    config: EvaluateConfig | None = None,
    truth_segments: Iterable[str] | None = None,
    source: str = "<signs>",
    truth_inventory: pd.DataFrame | None = None,
) -> StageResult[dict]:
    """The ``evaluate`` stage: match ``signs`` (a ``signs`` table) against the truth in
    ``annotations``.

    ``truth_segments``: the segments the truth covers, including segments without any sign
    (a survey's frames know them, an annotations table does not); default: the segments of
    ``annotations``. Predictions in other segments count as FPs and are named in
    ``metrics["segments_missing_truth"]``. The result's table is the ``matches`` table, its
    summary the metrics dict (:func:`compute_metrics` plus ``radius_m``, ``match_class``,
    ``segments_missing_truth`` and ``n_segments``; ``metrics.json``). Never raises for empty
    inputs: no truth signs give tp = 0, recall None; no predictions give precision None.
    ``truth_inventory``: a synthetic world's ``truth_signs`` table (posts, slots, facings) for
    the inventory figures (:mod:`signhunter.evaluate.inventory`); without it those that need
    it are None.
    """
    config = config or EvaluateConfig()
    pred = to_pandas(to_arrow(signs, SIGNS, source))
    truth = truth_signs(annotations)
    covered = set(map(str, truth["segment"]))
    if truth_segments is not None:
        covered |= set(map(str, truth_segments))
    missing = sorted(set(map(str, pred["segment"])) - covered)
    matches = match_signs(pred, truth, config.radius_m, config.match_class, config.label_cost_m)
    matches = add_inventory_columns(matches, pred, truth, truth_inventory)
    metrics = compute_metrics(matches)
    for seg in sorted(covered - set(metrics["per_segment"])):  # truth segments with nothing
        metrics["per_segment"][seg] = summarize(matches.iloc[:0])
    metrics["per_segment"] = dict(sorted(metrics["per_segment"].items()))
    metrics.update(
        {
            "radius_m": float(config.radius_m),
            "match_class": bool(config.match_class),
            "label_cost_m": float(config.label_cost_m),
            "segments_missing_truth": missing,
            "n_segments": len(covered | set(map(str, pred["segment"]))),
        }
    )
    return StageResult("evaluate", matches, metrics, evaluate_metadata(config, source))
