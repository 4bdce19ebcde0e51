"""A ridge logistic regression over standardised cues: the parts the sign confidence
(:mod:`signhunter.condense.confidence`) and the label confidence
(:mod:`signhunter.condense.label_confidence`) share. Arrays in, arrays out.

``p = sigmoid(bias + sum_i weights_i (x_i - mean_i) / scale_i)``; a NaN cue (not read for a
sign) is left out of its column's mean and scale and counts as the mean.
"""

from __future__ import annotations

import math

import numpy as np

from signhunter.errors import ConfigError


def sigmoid(z: np.ndarray) -> np.ndarray:
    return np.exp(-np.logaddexp(0.0, -z))


def standardised(x: np.ndarray, mean: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``(x - mean) / scale``, 0 where ``x`` is NaN (a cue not read: its mean)."""
    z = (x - mean) / scale
    return np.where(np.isnan(z), 0.0, z)


def column_means(x: np.ndarray) -> np.ndarray:
    """Each column's mean over its values read (NaN left out; 0 for a column of none)."""
    read = ~np.isnan(x)
    count = read.sum(axis=0)
    return np.where(read, x, 0.0).sum(axis=0) / np.maximum(count, 1)


def column_scales(x: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """Each column's standard deviation over its values read; 1 for a constant column (its
    weight then stays about 0 under the penalty)."""
    read = ~np.isnan(x)
    var = np.where(read, (x - mean) ** 2, 0.0).sum(axis=0) / np.maximum(read.sum(axis=0), 1)
    scale = np.sqrt(var)
    scale[scale <= 1e-12] = 1.0
    return scale


def fit_logistic(
    x: np.ndarray, y: np.ndarray, l2: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(mean, scale, weights, bias)`` of the logistic model of ``y`` (0 or 1) over the
    columns of ``x`` (NaN: not read), standardised; ``l2`` the ridge on the weights (not the
    bias); L-BFGS from zero, so deterministic."""
    from scipy.optimize import minimize

    mean = column_means(x)
    scale = column_scales(x, mean)
    z = standardised(x, mean, scale)

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        s = w[0] + z @ w[1:]
        p = sigmoid(s)
        value = np.sum(np.logaddexp(0.0, s) - y * s) + 0.5 * l2 * np.sum(w[1:] ** 2)
        grad = np.concatenate([[np.sum(p - y)], z.T @ (p - y) + l2 * w[1:]])
        return float(value), grad

    w = minimize(loss, np.zeros(x.shape[1] + 1), jac=True, method="L-BFGS-B").x
    return mean, scale, w[1:], float(w[0])


def check_logistic(what: str, n: int, one_per: str, mean, scale, weights, bias) -> None:
    """ConfigError (prefixed ``what``) unless ``mean``, ``scale`` and ``weights`` hold ``n``
    finite numbers each (``one_per``: what each is for, in the message), every scale > 0 and
    ``bias`` finite."""
    for name, values in (("mean", mean), ("scale", scale), ("weights", weights)):
        if len(values) != n:
            raise ConfigError(
                f"{what}: {name} has {len(values)} values, expected {n} (one per {one_per})"
            )
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise ConfigError(f"{what}: {name} holds a value that is not finite")
    if any(s <= 0 for s in scale):
        raise ConfigError(f"{what}: every scale must be > 0")
    if not (isinstance(bias, (int, float)) and math.isfinite(bias)):
        raise ConfigError(f"{what}: bias must be finite, got {bias!r}")
