"""How sure a sign's label is: the probability that its voted label is the sign's code.

The label vote's ``label_score`` is the winner's share of the vote: a sign seen once has a
share of 1 whatever its one crop looked like, and on the seven validation worlds the true
positives of share 1 carry the right code 0.95 of the time, those seen once 0.82 and those
whose strongest detection scored under 0.3 under half (docs/results.md, "How sure a label
is"). ``label_confidence`` is a logistic regression over four cues of the sign that say how
much evidence the vote had (:data:`LABEL_CUES`), each standardised, fitted on the true
positives of annotated worlds, labelled right or wrong (``python -m
benchmarks.label_calibration``): the probability an inspector reads to know which labels to
check, calibrated where it was fitted. The file is JSON (``condense/label_confidence.json``
in the shipped weights; kind ``label-confidence``), nothing is unpickled.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.condense.logistic import check_logistic, fit_logistic, sigmoid, standardised
from signhunter.errors import ConfigError, ModelError

KIND = "label-confidence"  # its header's kind (signhunter.modelio)
LABEL_CONFIDENCE_FILE = "condense/label_confidence.json"  # in signhunter/weights
# the cues, each read from a signs table's columns (label_cues)
LABEL_CUES = ("label_score", "log_detections", "max_score", "mean_score")


def label_cues(signs: pd.DataFrame) -> np.ndarray:
    """The rows of :data:`LABEL_CUES` of each sign of ``signs``: its ``label_score``, the log
    of its ``n_detections``, its ``max_score`` (its ``score`` where the table has none) and
    its mean detection ``score``; a value missing stays NaN (the model counts it as its mean).
    ValueError naming a missing column."""
    missing = [c for c in ("label_score", "n_detections", "score") if c not in signs.columns]
    if missing:
        raise ValueError(f"the signs lack {', '.join(missing)} (needed for the label confidence)")

    def column(name: str) -> np.ndarray:
        values = pd.to_numeric(signs[name], errors="coerce")
        return values.to_numpy(np.float64, na_value=np.nan)

    score = column("score")
    top = column("max_score") if "max_score" in signs else score
    top = np.where(np.isnan(top), score, top)  # a row without its own: the mean score
    n = np.maximum(column("n_detections"), 1.0)
    return np.stack([column("label_score"), np.log(n), top, score], axis=1)


@dataclass(frozen=True)
class LabelConfidence:
    """``p = 1 / (1 + exp(-(bias + sum_i weights_i (x_i - mean_i) / scale_i)))`` over the
    cues :data:`LABEL_CUES`, in that order. ``provenance``: free JSON (the command, the data,
    the figures)."""

    mean: tuple[float, ...]
    scale: tuple[float, ...]
    weights: tuple[float, ...]
    bias: float
    provenance: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        check_logistic(
            "label confidence",
            len(LABEL_CUES),
            f"cue: {', '.join(LABEL_CUES)}",
            self.mean,
            self.scale,
            self.weights,
            self.bias,
        )

    def predict(self, cues: np.ndarray) -> np.ndarray:
        """The probability of each row of ``cues`` (:func:`label_cues`); a NaN cue counts as
        its mean (it adds nothing)."""
        x = np.asarray(cues, dtype=np.float64).reshape(-1, len(LABEL_CUES))
        z = standardised(x, np.asarray(self.mean), np.asarray(self.scale))
        return sigmoid(self.bias + z @ np.asarray(self.weights))

    def to_dict(self) -> dict:
        from signhunter.modelio import header_doc

        body = {
            "cues": list(LABEL_CUES),
            "mean": list(self.mean),
            "scale": list(self.scale),
            "weights": list(self.weights),
            "bias": self.bias,
        }
        return header_doc(KIND, {"model": body}, self.provenance)

    @classmethod
    def from_dict(cls, doc, source: str | Path = "<label confidence>") -> LabelConfidence:
        """Build from :meth:`to_dict`'s document; a one-line :class:`ModelError` naming
        ``source`` for anything else (another kind, other cues, a value missing or bad)."""
        from signhunter.modelio import parse_header

        header = parse_header(doc, KIND, source)
        body = header.section("model")
        try:
            if tuple(body["cues"]) != LABEL_CUES:
                raise ConfigError(
                    f"label confidence: cues {body['cues']!r}, expected {list(LABEL_CUES)!r}"
                )
            return cls(
                mean=tuple(float(v) for v in body["mean"]),
                scale=tuple(float(v) for v in body["scale"]),
                weights=tuple(float(v) for v in body["weights"]),
                bias=float(body["bias"]),
                provenance=dict(header.provenance),
            )
        except KeyError as err:
            raise ModelError(f"the label confidence lacks {err.args[0]!r}", source) from None
        except (TypeError, ValueError, ConfigError) as err:
            raise ModelError(str(err).splitlines()[0], source) from None


def fit_label_confidence(
    cues: np.ndarray, right: np.ndarray, l2: float = 1.0, provenance: dict | None = None
) -> LabelConfidence:
    """The logistic model of ``right`` (a sign's label is its truth's code) over ``cues``
    (rows of :func:`label_cues`), standardised, ridge ``l2`` on the weights, L-BFGS from zero
    (deterministic). ValueError with fewer than two signs of either kind or a cue not finite."""
    x = np.asarray(cues, dtype=np.float64).reshape(-1, len(LABEL_CUES))
    y = np.asarray(right, dtype=np.float64)
    if len(y) != len(x):
        raise ValueError(f"{len(x)} cue rows but {len(y)} labels")
    if y.sum() < 2 or (1 - y).sum() < 2:
        raise ValueError(
            f"need at least two right and two wrong labels to fit, got {int(y.sum())} right and "
            f"{int((1 - y).sum())} wrong"
        )
    if not np.isfinite(x).all():
        raise ValueError("a label cue is not finite")
    mean, scale, weights, bias = fit_logistic(x, y, l2)
    return LabelConfidence(
        mean=tuple(map(float, mean)),
        scale=tuple(map(float, scale)),
        weights=tuple(map(float, weights)),
        bias=bias,
        provenance=provenance or {},
    )


def default_label_confidence_path() -> Path:
    from signhunter.weights import shipped

    return shipped(LABEL_CONFIDENCE_FILE)


def load_label_confidence(path: str | Path | None = None) -> LabelConfidence:
    """The model in ``path`` (None: the shipped one); a one-line ModelError naming the file."""
    path = Path(path) if path is not None else default_label_confidence_path()
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ModelError(f"not valid JSON ({str(err).splitlines()[0]})", path) from None
    return LabelConfidence.from_dict(doc, path)


def save_label_confidence(model: LabelConfidence, path: str | Path) -> Path:
    """Write the model's JSON atomically."""
    from signhunter.tables import atomic_write_text

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(model.to_dict(), indent=1, sort_keys=True) + "\n")
    return path
