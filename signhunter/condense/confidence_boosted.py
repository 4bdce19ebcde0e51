"""The sign confidence as boosted trees over the cues: the second kind of confidence model.

The logistic model (:mod:`signhunter.condense.confidence`) adds the cues' evidence up one cue
at a time; a track of one detection is weighed as a long one with a single weak score less.
Trees weigh the cues together: one sighting is a sign when the crop classifier is sure and the
box has its label's shape, a doubtful one when it lies beside a stronger look-alike
(:mod:`signhunter.condense.trees`, Newton boosting of small best-first trees). A missing cue
counts as its training mean, as in the logistic model, and the file is JSON (no pickles).

The threshold is chosen out of sample: trees fitted on all the signs place each of them by
what they learned from it, and the F1-best cut over those confidences keeps too many. The
signs are dealt into ``THRESHOLD_FOLDS`` contiguous blocks (the tables list them segment by
segment, so a block holds out whole segments but at its ends), each block is predicted by trees
fitted on the others. Over those predictions the F1 of a cut is flat over a wide range (on
the seven validation worlds' 1102 signs, 0.874-0.876 from 0.25 to 0.45) and its argmax
wanders within it from one set of signs to the next (0.22-0.49 over the six folds of
``benchmarks.sign_filters``), so the cut stored is the middle of that plateau: the median of
the cuts whose F1 is within ``PLATEAU_F1`` of the best (the lower middle one, so that it is
itself one of them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.condense.logistic import column_means, sigmoid
from signhunter.condense.trees import BoostingParams, Tree, boosted_margin, fit_boosted
from signhunter.errors import ConfigError, ModelError

THRESHOLD_FOLDS = 5
PLATEAU_F1 = 0.002  # cuts this close to the best F1 are as good: the middle one is kept
TYPE = "boosted"  # the model body's "type"


@dataclass(frozen=True)
class BoostedConfidence:
    """``p = sigmoid(base_margin + sum of the trees' margins)`` over the cues ``features`` (a
    NaN cue replaced by its ``mean``). ``threshold``: condense's default cut; ``params``: how
    the trees were grown (for the record); ``provenance``: free JSON."""

    features: tuple[str, ...]
    mean: tuple[float, ...]
    base_margin: float
    trees: tuple[Tree, ...]
    threshold: float = 0.5
    params: BoostingParams = field(default_factory=BoostingParams)
    provenance: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        from signhunter.condense.cues import check_model_features

        n = check_model_features(self.features)
        if len(self.mean) != n or not all(math.isfinite(v) for v in self.mean):
            raise ConfigError(
                f"confidence model: mean must hold {n} finite values (one per feature), "
                f"got {len(self.mean)}"
            )
        if not math.isfinite(self.base_margin):
            raise ConfigError(
                f"confidence model: base_margin must be finite, got {self.base_margin!r}"
            )
        if not self.trees:
            raise ConfigError("confidence model: no trees")
        for i, tree in enumerate(self.trees):
            if (tree.feature >= n).any():
                raise ConfigError(
                    f"confidence model: tree {i} splits on feature {int(tree.feature.max())} of {n}"
                )
        if not 0.0 <= self.threshold <= 1.0:
            raise ConfigError(
                f"confidence model: threshold must be in [0, 1], got {self.threshold!r}"
            )

    def predict(self, features: pd.DataFrame) -> np.ndarray:
        """The confidence of each row of ``features`` (columns named as :attr:`features`); a NaN
        cue counts as its training mean."""
        from signhunter.condense.cues import model_inputs

        x = model_inputs(features, self.features)
        x = np.where(np.isnan(x), np.asarray(self.mean), x)
        return sigmoid(boosted_margin(self.base_margin, list(self.trees), x))

    def to_dict(self) -> dict:
        from signhunter.condense.confidence import KIND
        from signhunter.modelio import header_doc

        body = {
            "type": TYPE,
            "features": list(self.features),
            "mean": list(self.mean),
            "base_margin": self.base_margin,
            "threshold": self.threshold,
            "params": asdict(self.params),
            "trees": [t.to_dict() for t in self.trees],
        }
        return header_doc(KIND, {"model": body}, self.provenance)

    @classmethod
    def from_body(cls, body: dict, provenance: dict, source: str | Path) -> BoostedConfidence:
        """Build from the ``model`` section of :meth:`to_dict`'s document; a one-line
        :class:`ModelError` naming ``source`` for anything else."""
        try:
            return cls(
                features=tuple(body["features"]),
                mean=tuple(float(v) for v in body["mean"]),
                base_margin=float(body["base_margin"]),
                trees=_trees(body["trees"]),
                threshold=float(body.get("threshold", 0.5)),
                params=BoostingParams(**body.get("params", {})),
                provenance=dict(provenance),
            )
        except KeyError as err:
            raise ModelError(f"the model lacks {err.args[0]!r}", source) from None
        except (TypeError, ValueError, ConfigError) as err:
            raise ModelError(str(err).splitlines()[0], source) from None


def _trees(docs) -> tuple[Tree, ...]:
    """The trees of a model body; a ValueError naming the tree that is wrong."""
    if not isinstance(docs, list):
        raise ValueError("trees must be a list")
    out = []
    for i, doc in enumerate(docs):
        try:
            out.append(Tree.from_dict(doc))
        except KeyError as err:
            raise ValueError(f"tree {i} lacks {err.args[0]!r}") from None
        except (TypeError, ValueError) as err:
            raise ValueError(f"tree {i}: {str(err).splitlines()[0]}") from None
    return tuple(out)


def fit_boosted_confidence(
    features: pd.DataFrame,
    is_true: np.ndarray,
    n_truth: int,
    names: Sequence[str],
    params: BoostingParams | None = None,
    provenance: dict | None = None,
) -> BoostedConfidence:
    """Trees over the cues ``names`` of signs labelled ``is_true``; the threshold out of sample
    (module docstring). Raises ValueError with fewer than two signs of either kind, too few
    signs for the folds, or an infinite cue."""
    params = params or BoostingParams()
    y = np.asarray(is_true, dtype=bool)
    if len(y) != len(features):
        raise ValueError(f"{len(features)} feature rows but {len(y)} labels")
    if y.sum() < 2 or (~y).sum() < 2:
        raise ValueError(
            f"need at least two true and two false signs to fit, got {int(y.sum())} true and "
            f"{int((~y).sum())} false"
        )
    if len(y) < THRESHOLD_FOLDS * 2:
        raise ValueError(f"need at least {THRESHOLD_FOLDS * 2} signs to fit trees, got {len(y)}")
    x = features[list(names)].to_numpy(np.float64)
    if np.isinf(x).any():
        raise ValueError("a feature value is infinite")
    mean = column_means(x)  # a cue not read for a sign counts as the mean of those read
    filled = np.where(np.isnan(x), mean, x)
    base, trees = fit_boosted(filled, y, params)
    held_out = np.empty(len(y))
    for block in np.array_split(np.arange(len(y)), THRESHOLD_FOLDS):
        rest = np.setdiff1d(np.arange(len(y)), block)
        b, t = fit_boosted(filled[rest], y[rest], params)
        held_out[block] = boosted_margin(b, t, filled[block])
    threshold = plateau_threshold(sigmoid(held_out), y, n_truth)
    model = BoostedConfidence(
        features=tuple(names),
        mean=tuple(map(float, mean)),
        base_margin=base,
        trees=tuple(trees),
        params=params,
        provenance=provenance or {},
    )
    return replace(model, threshold=threshold)


def plateau_threshold(
    p: np.ndarray, is_true: np.ndarray, n_truth: int, tolerance: float = PLATEAU_F1
) -> float:
    """The middle one (the lower of two middles) of the cuts whose F1 of keeping ``p >= cut``
    against ``n_truth`` truth signs is within ``tolerance`` of the best (module docstring). The
    cuts are 0 and the midpoints between the sorted distinct confidences rounded to 3 decimals,
    so the one returned is itself a cut of near-best F1 (a median of two cuts apart could fall
    between them, where F1 is worse) and keeps, at 4 decimals, the signs it was scored by."""
    from signhunter.condense.confidence import kept_f1

    levels = np.unique(np.round(np.asarray(p, np.float64), 3))
    cuts = np.round(np.concatenate([[0.0], (levels[:-1] + levels[1:]) / 2]), 4)
    f1 = np.array([kept_f1(is_true, p >= c, n_truth) for c in cuts])
    near = np.flatnonzero(f1 >= f1.max() - tolerance)
    return float(cuts[near[(len(near) - 1) // 2]])
