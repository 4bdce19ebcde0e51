"""Pairing the signs of one road across two surveys, and the change of each pair.

Every sign gets a 2-D covariance of its position in metres east/north
(:func:`sign_covariances`): the table's own ``cov_ee_m2, cov_en_m2, cov_nn_m2`` where a row has
them (plus ``floor_m**2`` on both axes), else ``sigma_m**2 + spread_m**2 / n_views`` on both
axes where it has ``spread_m`` and ``n_views``, else ``sigma_m**2``. Two positions are the
same place when the squared Mahalanobis distance of their difference under the sum of the two
covariances,
``d2 = e^T (C_old + C_new)^-1 e``, is at most the chi-square quantile of 2 degrees of freedom
at ``level`` (:attr:`ChangesConfig.threshold`).

A pair (old i, new j) of one road is allowed when ``facing_deg`` (where both have it; else
``side``) does not say the two serve different directions, and either their labels agree and
they lie within ``gate_m`` of each other, or their labels differ and they are at the same
place. Its cost is ``d2``, plus
the threshold for a label change (a same-label partner at the same place is always preferred),
plus :data:`SLOT_COST` for different slots on a post. :func:`signhunter.assignment.assign`
(scipy's ``linear_sum_assignment`` over the gated costs) takes the most pairs, then the least
total cost. A pair is ``unchanged`` (same label, same place), ``moved`` (same label, not the
same place) or ``replaced`` (another label at the same place); an old sign left over is
``removed``, a new one ``added``.

With ``align``, the new survey's positions are first shifted by the road's median displacement
of the same-label pairs within the gate (at least ``min_align_pairs`` of them): a GPS bias that
lasts a whole drive moves every sign of a survey alike and is no change on the ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from signhunter.assignment import assign
from signhunter.changes.config import SLOT_COST, ChangesConfig
from signhunter.condense.stitch import look_alike
from signhunter.geo import HAVERSINE_R, angle_diff_deg

COV_COLUMNS = ("cov_ee_m2", "cov_en_m2", "cov_nn_m2")
SOURCES = ("covariance", "spread", "constant")  # where a sign's covariance came from
SIDES = ("left", "right")  # other values (unknown, missing) say nothing


def _column(df: pd.DataFrame, name: str) -> np.ndarray:
    if name not in df.columns:
        return np.full(len(df), np.nan)
    return pd.to_numeric(df[name], errors="coerce").to_numpy(np.float64, na_value=np.nan)


def sign_covariances(
    df: pd.DataFrame, sigma_m: float, floor_m: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """``(cov, source)``: an (n, 2, 2) array of east/north covariances in m^2 and, per sign,
    which of :data:`SOURCES` gave it (module docstring); ``floor_m**2`` is added on both axes
    to a table's own covariance. A covariance that is not finite or not positive definite
    falls back like a missing one."""
    n = len(df)
    ee, en, nn = (_column(df, c) for c in COV_COLUMNS)
    own = np.isfinite(ee) & np.isfinite(en) & np.isfinite(nn) & (ee > 0) & (nn > 0)
    own &= ee * nn - en * en > 0
    spread, views = _column(df, "spread_m"), _column(df, "n_views")
    has_spread = ~own & np.isfinite(spread) & (spread >= 0) & np.isfinite(views) & (views >= 1)
    var = np.full(n, sigma_m**2)
    var[has_spread] += spread[has_spread] ** 2 / views[has_spread]
    cov = np.zeros((n, 2, 2))
    cov[:, 0, 0] = cov[:, 1, 1] = var
    cov[own, 0, 0], cov[own, 0, 1], cov[own, 1, 0], cov[own, 1, 1] = (
        ee[own] + floor_m**2,
        en[own],
        en[own],
        nn[own] + floor_m**2,
    )
    source = np.where(own, SOURCES[0], np.where(has_spread, SOURCES[1], SOURCES[2]))
    return cov, source.astype(object)


def mahalanobis2(e: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``e^T s^-1 e`` for displacements ``e`` (..., 2) and covariances ``s`` (..., 2, 2)."""
    a, b, d = s[..., 0, 0], s[..., 0, 1], s[..., 1, 1]
    det = a * d - b * b
    x, y = e[..., 0], e[..., 1]
    return (d * x * x - 2.0 * b * x * y + a * y * y) / det


def _refused(old: pd.DataFrame, new: pd.DataFrame, facing_gate_deg: float) -> np.ndarray:
    """(n_old, n_new) True where facing (where both signs have it) or else side says the two
    serve different directions. Facing decides where it is known: the side of a sign seen from
    far off is the coarser estimate (a sign beside the road's centre line flips it)."""
    fo, fn = _column(old, "facing_deg"), _column(new, "facing_deg")
    both = np.isfinite(fo)[:, None] & np.isfinite(fn)[None, :]
    with np.errstate(invalid="ignore"):
        out = both & (np.abs(angle_diff_deg(fo[:, None], fn[None, :])) > facing_gate_deg)
    if "side" in old.columns and "side" in new.columns:
        so = old["side"].astype(object).to_numpy()[:, None]
        sn = new["side"].astype(object).to_numpy()[None, :]
        known = np.isin(so, SIDES) & np.isin(sn, SIDES) & ~both
        out |= known & (so != sn)
    return out


def _label_differs(
    old: pd.DataFrame,
    new: pd.DataFrame,
    min_score: float,
    trust: str = "label_score",
    look_alike_changes: bool = True,
) -> np.ndarray:
    """(n_old, n_new) True where the labels differ and the difference is trusted (both scores
    at least ``min_score`` in the column ``trust``, a table without it read by its
    ``label_score``; a table without either trusted; and, without ``look_alike_changes``, the
    two labels of different looks: :func:`~signhunter.condense.stitch.look_alike`)."""
    lo = old["label"].astype(str).to_numpy()[:, None]
    ln = new["label"].astype(str).to_numpy()[None, :]
    so, sn = (_column(t, trust if trust in t else "label_score") for t in (old, new))
    doubt = np.zeros((len(old), len(new)), dtype=bool)
    with np.errstate(invalid="ignore"):
        doubt |= (np.isfinite(so) & (so < min_score))[:, None]
        doubt |= (np.isfinite(sn) & (sn < min_score))[None, :]
    if not look_alike_changes:  # codes of one look are what a reading confuses
        look_o = [look_alike(x) for x in lo[:, 0]]
        look_n = [look_alike(x) for x in ln[0]]
        doubt |= np.array([[a == b for b in look_n] for a in look_o], dtype=bool).reshape(
            doubt.shape
        )
    return (lo != ln) & ~doubt


def _slot_differs(old: pd.DataFrame, new: pd.DataFrame) -> np.ndarray:
    a, b = _column(old, "slot"), _column(new, "slot")
    both = np.isfinite(a)[:, None] & np.isfinite(b)[None, :]
    return both & (a[:, None] != b[None, :])


@dataclass
class RoadPairs:
    """The pairing of one road: pairs ``(rows, cols)`` into old and new, their change, ``d2``
    and aligned displacement (metres east/north), the shift removed and how many pairs gave it."""

    rows: np.ndarray
    cols: np.ndarray
    change: list[str]
    d2: np.ndarray
    displacement: np.ndarray
    sigma_m: np.ndarray
    shift: tuple[float, float]
    align_pairs: int


def _en(df: pd.DataFrame, lat0: float, lon0: float) -> np.ndarray:
    """Metres east/north of ``(lat0, lon0)`` on the Haversine sphere (equirectangular at the
    road's mean latitude): the scale of the reported Haversine distances, to ~1e-6 over a road."""
    lat, lon = df["lat"].to_numpy(np.float64), df["lon"].to_numpy(np.float64)
    north = np.radians(lat - lat0) * HAVERSINE_R
    east = np.radians((lon - lon0 + 180.0) % 360.0 - 180.0) * HAVERSINE_R * np.cos(np.radians(lat0))
    return np.stack([east, north], axis=-1).reshape(len(df), 2)


def pair_road(
    old: pd.DataFrame, new: pd.DataFrame, cov_old, cov_new, config: ChangesConfig
) -> RoadPairs:
    """Pair the signs of one road (``old``, ``new``: its rows of two ``signs`` tables, with
    their covariances from :func:`sign_covariances`); see the module docstring."""
    empty = np.zeros(0, dtype=np.int64)
    if old.empty or new.empty:
        return RoadPairs(
            empty, empty, [], np.zeros(0), np.zeros((0, 2)), np.zeros(0), (0.0, 0.0), 0
        )
    both = pd.concat([old[["lat", "lon"]], new[["lat", "lon"]]])
    lat0, lon0 = float(both["lat"].mean()), float(both["lon"].mean())
    xo, xn = _en(old, lat0, lon0), _en(new, lat0, lon0)
    refused = _refused(old, new, config.facing_gate_deg)
    differs = _label_differs(
        old, new, config.min_label_score, config.label_trust, config.look_alike_changes
    )
    shift, n_align = np.zeros(2), 0
    if config.align:
        dist = np.linalg.norm(xn[None, :, :] - xo[:, None, :], axis=-1)
        cost = np.where(~refused & ~differs & (dist <= config.gate_m), dist, np.nan)
        r, c = assign(cost, cutoff=np.inf)
        if len(r) >= config.min_align_pairs:
            shift, n_align = np.median(xn[c] - xo[r], axis=0), len(r)
    e = (xn - shift)[None, :, :] - xo[:, None, :]  # (n_old, n_new, 2)
    s = cov_old[:, None, :, :] + cov_new[None, :, :, :]
    d2 = mahalanobis2(e, s)
    dist = np.linalg.norm(e, axis=-1)
    same_place = d2 <= config.threshold
    allowed = ~refused & np.where(differs, same_place, dist <= config.gate_m)
    cost = d2 + np.where(differs, config.threshold, 0.0) + SLOT_COST * _slot_differs(old, new)
    rows, cols = assign(np.where(allowed, cost, np.nan), cutoff=np.inf)
    change = [
        "replaced" if differs[i, j] else "unchanged" if same_place[i, j] else "moved"
        for i, j in zip(rows, cols, strict=True)
    ]
    sigma = np.sqrt(np.trace(s[rows, cols], axis1=-2, axis2=-1) / 2.0)
    return RoadPairs(
        rows,
        cols,
        change,
        d2[rows, cols],
        e[rows, cols],
        sigma,
        (float(shift[0]), float(shift[1])),
        n_align,
    )
