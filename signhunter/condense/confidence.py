"""How likely a condensed sign is a real sign: a logistic model over what its track says.

Beyond the paper. Its pipeline keeps one sign per track, so every false detection the tracker
turns into a track, and every fragment of a sign's track, is a false positive on the map. At
one frame a second many true signs are seen once or twice too (on a highway a sign is in view
for two frames), so no cut on the number of detections separates the two (docs/condense.md
has the figures). What does separate them is several weak cues together: how many detections,
how sure each was, how large the sign grew in the frame, how close the camera came, whether
another sign lies right beside it (a fragment of that one's track), whether the track was cut
short by the end of the segment, how sure the crop classifier was of the label and that the
crop is a sign at all, whether the box has the shape of the sign its label names, how far from
the road it stands, whether a stronger track of a look-alike label lies beside it (the cues:
:mod:`signhunter.condense.cues`). A logistic regression weighs them; it is fitted on condensed
signs labelled true or false by matching against annotated segments that no other model was
trained on (``signhunter train confidence``), and stored as JSON (no pickles). A model names
the cues it weighs, so a model of fewer cues still loads and predicts.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from signhunter.condense.cues import (
    FEATURES,
    NEAREST_CAP_M,
    check_model_features,
    model_inputs,
    sign_features,
)
from signhunter.condense.logistic import check_logistic, fit_logistic, sigmoid, standardised
from signhunter.errors import ConfigError, ModelError
from signhunter.modelio import header_doc, parse_header

if TYPE_CHECKING:
    from signhunter.condense.confidence_boosted import BoostedConfidence

KIND = "confidence"  # its header's kind (signhunter.modelio)
__all__ = [
    "FEATURES",
    "KIND",
    "MODEL_TYPES",
    "NEAREST_CAP_M",
    "ConfidenceModel",
    "best_threshold",
    "confidence_from_dict",
    "default_confidence_path",
    "fit_confidence",
    "kept_f1",
    "load_confidence",
    "save_confidence",
    "sign_features",
]


def default_confidence_path() -> Path:
    """The shipped default: ``signhunter/weights/condense/confidence.json``."""
    from signhunter.weights import shipped

    return shipped("condense/confidence.json")


@dataclass(frozen=True)
class ConfidenceModel:
    """``p = 1 / (1 + exp(-(bias + sum_i weights_i * (x_i - mean_i) / scale_i)))``.

    ``features``: names from :data:`FEATURES`, in the order of ``mean``, ``scale`` and
    ``weights``. ``threshold``: the confidence condense keeps a sign at by default (the one
    that gave the best F1 where the model was fitted). ``provenance``: free JSON (the training
    command, the data, the in-sample figures).
    """

    features: tuple[str, ...]
    mean: tuple[float, ...]
    scale: tuple[float, ...]
    weights: tuple[float, ...]
    bias: float
    threshold: float = 0.5
    provenance: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        n = check_model_features(self.features)
        check_logistic(
            "confidence model", n, "feature", self.mean, self.scale, self.weights, self.bias
        )
        if not 0.0 <= self.threshold <= 1.0:
            raise ConfigError(
                f"confidence model: threshold must be in [0, 1], got {self.threshold!r}"
            )

    def predict(self, features: pd.DataFrame) -> np.ndarray:
        """The confidence of each row of ``features`` (columns named as :attr:`features`); a NaN
        cue counts as its training mean (it adds nothing to the sum)."""
        x = model_inputs(features, self.features)
        z = standardised(x, np.asarray(self.mean), np.asarray(self.scale))
        return sigmoid(self.bias + z @ np.asarray(self.weights))

    def to_dict(self) -> dict:
        doc = asdict(self)
        provenance = doc.pop("provenance")
        body = {"model": {k: list(v) if isinstance(v, tuple) else v for k, v in doc.items()}}
        return header_doc(KIND, body, provenance)

    @classmethod
    def from_dict(cls, doc: dict, source: str | Path = "<confidence model>") -> ConfidenceModel:
        """Build from :meth:`to_dict`'s document; a one-line :class:`ModelError` naming
        ``source`` for anything else."""
        header = parse_header(doc, KIND, source)
        body = header.section("model")
        try:
            return cls(
                features=tuple(body["features"]),
                mean=tuple(float(v) for v in body["mean"]),
                scale=tuple(float(v) for v in body["scale"]),
                weights=tuple(float(v) for v in body["weights"]),
                bias=float(body["bias"]),
                threshold=float(body.get("threshold", 0.5)),
                provenance=dict(header.provenance),
            )
        except KeyError as err:
            raise ModelError(f"the model lacks {err.args[0]!r}", source) from None
        except (TypeError, ValueError, ConfigError) as err:
            raise ModelError(str(err).splitlines()[0], source) from None


MODEL_TYPES = ("logistic", "boosted")  # the kinds of confidence model; the first the default


def fit_confidence(
    features: pd.DataFrame,
    is_true: np.ndarray,
    n_truth: int,
    l2: float = 1.0,
    names: Sequence[str] | None = None,
    provenance: dict | None = None,
    model_type: str = "logistic",
    boosting=None,
) -> ConfidenceModel | BoostedConfidence:
    """Fit a confidence model of ``model_type`` (:data:`MODEL_TYPES`): ``boosted``, trees
    grown as ``boosting`` says (:class:`signhunter.condense.trees.BoostingParams`; None: its
    defaults), :func:`signhunter.condense.confidence_boosted.fit_boosted_confidence`; else the
    logistic model below.

    Fit the logistic model to signs labelled true (``is_true``) or false, and choose its
    threshold: the confidence that maximises F1 over these signs, given that ``n_truth`` truth
    signs exist (so a dropped true sign costs recall).

    ``l2``: the ridge penalty on the standardised weights (not on the bias); deterministic
    (L-BFGS from zero). A NaN cue (not read for that sign) is left out of its mean and scale
    and counts as the mean. Raises ValueError with fewer than two signs of either kind or an
    infinite cue.
    """
    names = tuple(names or FEATURES)
    if model_type not in MODEL_TYPES:
        raise ConfigError(
            f"unknown confidence model type {model_type!r}: expected one of "
            + ", ".join(MODEL_TYPES)
        )
    if model_type == "boosted":
        from signhunter.condense.confidence_boosted import fit_boosted_confidence
        from signhunter.condense.trees import BoostingParams

        boosting = boosting or BoostingParams(l2=l2)  # the ridge on the leaves
        return fit_boosted_confidence(features, is_true, n_truth, names, boosting, provenance)
    y = np.asarray(is_true, dtype=np.float64)
    if len(y) != len(features):
        raise ValueError(f"{len(features)} feature rows but {len(y)} labels")
    if (y == 1).sum() < 2 or (y == 0).sum() < 2:
        raise ValueError(
            f"need at least two true and two false signs to fit, got {int((y == 1).sum())} "
            f"true and {int((y == 0).sum())} false"
        )
    x = features[list(names)].to_numpy(np.float64)
    if np.isinf(x).any():
        raise ValueError("a feature value is infinite")
    mean, scale, weights, bias = fit_logistic(x, y, l2)  # NaN: a cue not read for that sign
    model = ConfidenceModel(
        features=names,
        mean=tuple(map(float, mean)),
        scale=tuple(map(float, scale)),
        weights=tuple(map(float, weights)),
        bias=bias,
    )
    p = model.predict(features)
    threshold, _ = best_threshold(p, y.astype(bool), n_truth)
    return replace(model, threshold=threshold, provenance=provenance or {})


def best_threshold(p: np.ndarray, is_true: np.ndarray, n_truth: int) -> tuple[float, float]:
    """``(threshold, F1)``: keeping the signs with ``p >= threshold``, the best F1 against
    ``n_truth`` truth signs (``is_true``: which signs match one). Ties: the lower threshold
    (keep more). Thresholds are midpoints between sorted distinct confidences, rounded to 3
    decimals so the stored value reads cleanly."""
    p = np.asarray(p, np.float64)
    t = np.asarray(is_true, bool)
    best = (0.0, -1.0)
    levels = np.unique(np.round(p, 3))
    cands = np.concatenate([[0.0], (levels[:-1] + levels[1:]) / 2]) if len(levels) else [0.0]
    for c in cands:
        f1 = kept_f1(t, p >= c, n_truth)
        if f1 > best[1] + 1e-12:
            best = (round(float(c), 3), f1)
    return best


def kept_f1(is_true: np.ndarray, keep: np.ndarray, n_truth: int) -> float:
    """The F1 of keeping the signs where ``keep`` holds, ``is_true`` saying which signs match
    one of ``n_truth`` truth signs (a dropped true sign is a miss)."""
    is_true, keep = np.asarray(is_true, bool), np.asarray(keep, bool)
    tp = int((keep & is_true).sum())
    fp = int((keep & ~is_true).sum())
    denom = 2 * tp + fp + (n_truth - tp)
    return 2 * tp / denom if denom else 0.0


def save_confidence(model: ConfidenceModel | BoostedConfidence, path: str | Path) -> Path:
    """Write the model's JSON atomically (a boosted model's trees one to a line)."""
    from signhunter.tables import atomic_write_text

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = model.to_dict()
    trees = doc["model"].get("trees")
    if trees is None:
        text = json.dumps(doc, indent=1, sort_keys=True)
    else:
        doc["model"]["trees"] = "@trees@"
        lines = ",\n".join(json.dumps(t, separators=(",", ":"), sort_keys=True) for t in trees)
        text = json.dumps(doc, indent=1, sort_keys=True).replace('"@trees@"', f"[\n{lines}\n]")
    atomic_write_text(path, text + "\n")
    return path


def load_confidence(path: str | Path | None = None) -> ConfidenceModel | BoostedConfidence:
    """The model at ``path`` (None: the shipped default); a one-line ModelError otherwise."""
    path = Path(path) if path is not None else default_confidence_path()
    if not path.is_file():
        raise ModelError("no such sign-confidence model file", path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ModelError(f"not valid JSON ({str(err).splitlines()[0]})", path) from None
    return confidence_from_dict(doc, path)


def confidence_from_dict(doc: dict, source: str | Path = "<confidence model>"):
    """A logistic or boosted model from its document, by the ``model`` section's ``type``
    (absent: logistic, as every file before the boosted kind); a one-line ModelError naming
    ``source`` for anything else."""
    header = parse_header(doc, KIND, source)
    model_type = header.section("model").get("type", "logistic")
    if model_type == "logistic":
        return ConfidenceModel.from_dict(doc, source)
    if model_type == "boosted":
        from signhunter.condense.confidence_boosted import BoostedConfidence

        return BoostedConfidence.from_body(header.section("model"), header.provenance, source)
    raise ModelError(
        f"unknown confidence model type {model_type!r}: expected one of " + ", ".join(MODEL_TYPES),
        source,
    )
