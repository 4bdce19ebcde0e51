"""Fitting the sign-confidence model: condensed signs labelled by matching them to the truth.

Algorithms only (tables in, arrays out); ``signhunter train confidence`` reads the files. A sign
is labelled true when it claims a truth sign in a greedy matching that goes from the strongest
sign to the weakest (most detections first, then the higher mean score): each takes the nearest
truth sign within ``radius_m`` that no stronger sign took (class-agnostic, as the end-to-end F1
is scored). Why not the evaluation's optimal matching: where two signs of a map lie near one
truth sign (a sign's track broken in two, a look-alike beside it) that matching pairs the
*nearer* one, which is as often the weak fragment as the strong track; labelled so, the model
learns to keep fragments (a sign beside another looked more likely true, not less). The greedy
rule labels the fragment false and the track true, which is what the filter must do.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from signhunter.assignment import greedy_pairs
from signhunter.condense.confidence import (
    ConfidenceModel,
    fit_confidence,
    kept_f1,
    sign_features,
)
from signhunter.condense.config import CondenseConfig
from signhunter.condense.stage import condense_all
from signhunter.evaluate.config import EvaluateConfig
from signhunter.evaluate.matching import distance_matrix
from signhunter.evaluate.truth import truth_signs

if TYPE_CHECKING:
    from signhunter.condense.confidence_boosted import BoostedConfidence


@dataclass(frozen=True)
class LabelledSigns:
    """Every sign condensed from one tracks table: features, labels, and the truth's size."""

    features: pd.DataFrame
    is_true: np.ndarray
    n_truth: int

    @property
    def n_true(self) -> int:
        return int(self.is_true.sum())


def labelled_signs(
    tracks: pd.DataFrame,
    annotations: pd.DataFrame,
    config: CondenseConfig | None = None,
    radius_m: float = 15.0,
    truth_segments: Iterable[str] | None = None,
    source: str = "<tracks>",
) -> LabelledSigns:
    """Condense ``tracks`` as ``config`` says (no sign dropped), match against the truth signs
    of ``annotations`` within ``radius_m``, and return the features and labels.

    Only the segments of the truth are used (``truth_segments``, default those of
    ``annotations``): a sign of an unannotated segment says nothing.
    """
    config = replace(config or CondenseConfig(), sign_filter="none")
    covered = set(map(str, annotations["segment"]))
    if truth_segments is not None:
        covered |= set(map(str, truth_segments))
    tracks = tracks[tracks["segment"].astype(str).isin(covered)]
    stitched, signs = condense_all(tracks, config, source=source)
    EvaluateConfig(radius_m=radius_m)  # a radius that is not a positive number fails here
    truth = truth_signs(annotations)
    truth = truth[truth["segment"].astype(str).isin(covered)]
    is_true = strongest_first_labels(signs, truth, radius_m)
    return LabelledSigns(sign_features(stitched, signs), is_true, len(truth))


def strongest_first_labels(signs: pd.DataFrame, truth: pd.DataFrame, radius_m: float) -> np.ndarray:
    """Per sign of ``signs`` (same order): does it claim a truth sign of ``truth`` (from
    :func:`truth_signs`) in the strongest-first greedy matching (module docstring)?"""
    out = np.zeros(len(signs), dtype=bool)
    if signs.empty or truth.empty:
        return out
    t_groups = {str(k): g for k, g in truth.groupby("segment", sort=False)}
    for seg, group in signs.groupby("segment", sort=False):
        t = t_groups.get(str(seg))
        if t is None:
            continue
        order = group.sort_values(
            ["n_detections", "score", "sign_id"], ascending=[False, False, True], kind="stable"
        )
        # nearest first = highest minus-distance; within the radius = at least -radius
        for i, _ in greedy_pairs(-distance_matrix(order, t), -radius_m):
            out[signs.index.get_loc(order.index[i])] = True
    return out


def train_confidence(
    sets: Sequence[LabelledSigns],
    l2: float = 1.0,
    provenance: dict | None = None,
    names: Sequence[str] | None = None,
    model_type: str = "logistic",
    boosting=None,
) -> ConfidenceModel | BoostedConfidence:
    """One model of ``model_type`` over the signs of every set (pooled; the threshold maximises
    the pooled F1), weighing the cues ``names`` (None: every cue); ``boosting``: the trees'
    :class:`signhunter.condense.trees.BoostingParams` for the boosted type."""
    if not sets:
        raise ValueError("no labelled signs to fit the confidence model on")
    return fit_confidence(
        *pooled(sets),
        l2=l2,
        names=names,
        provenance=provenance,
        model_type=model_type,
        boosting=boosting,
    )


def pooled(sets: Sequence[LabelledSigns]) -> tuple[pd.DataFrame, np.ndarray, int]:
    """``(features, is_true, n_truth)`` of every set together."""
    features = pd.concat([s.features for s in sets], ignore_index=True)
    return features, np.concatenate([s.is_true for s in sets]), sum(s.n_truth for s in sets)


def training_figures(
    sets: Sequence[LabelledSigns], model: ConfidenceModel | BoostedConfidence
) -> dict:
    """What ``model`` does on the signs it was fitted to: their numbers, the F1 with every sign
    kept and at the model's threshold, how many it keeps (for the model's provenance)."""
    features, is_true, n_truth = pooled(sets)
    kept = model.predict(features) >= model.threshold
    return {
        "signs": int(len(is_true)),
        "true_signs": int(is_true.sum()),
        "truth_signs": int(n_truth),
        "f1_all_signs": kept_f1(is_true, np.ones_like(kept), n_truth),
        "f1_at_threshold": kept_f1(is_true, kept, n_truth),
        "kept": int(kept.sum()),
    }
