"""What a condensed sign's track says about whether it is a real sign: the confidence model's
cues (:mod:`signhunter.condense.confidence` weighs them).

Input contract of :func:`sign_features`: the tracks table after stitching (``track_id`` is the
sign's id) and the signs condensed from it, *before* any sign is dropped (the neighbour cues
look at all of them). ``class_score`` and ``sign_score`` are read where the tracks have them
(a two-stage detector writes them). A cue that cannot be read for a sign is NaN: the class and
sign scores of a track none of whose detections has them (a one-stage model's table), the
aspect of a label the catalogue does not know (a real-photograph code such as ``gtsdb-40``).
The model reads NaN as the cue's mean over its training signs, so it adds nothing to the sum
(:class:`signhunter.condense.confidence.ConfidenceModel`); every other cue is finite.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
import pandas as pd

from signhunter.geo import haversine_m

NEAREST_CAP_M = 100.0  # a sign with no other within this is "alone"; log-distance capped
MIN_LATERAL_M = 0.5  # the lateral cue's floor (log of it)

# name -> what it measures (the first seven are those of the first shipped model)
FEATURES: dict[str, str] = {
    "log_detections": "log of the number of detections in the sign's track",
    "mean_score": "mean detection score",
    "max_score": "highest detection score",
    "log_max_height_px": "log of the tallest box of the track (pixels)",
    "log_min_range_m": "log of the closest predicted camera-to-sign range (metres, at least 1)",
    "log_nearest_m": "log of the distance to the nearest other sign of the segment (0.5-100 m)",
    "at_segment_end": "1 when the track reaches the segment's first or last frame, else 0",
    "mean_class_score": "mean of the crop classifier's score of each detection's own label",
    "mean_sign_score": "mean probability that a crop is a sign at all (the crop classifier)",
    "aspect_mismatch": "|log| of the median box aspect over the catalogue aspect of its label",
    "log_lateral_m": "log of the median lateral offset of the sign from the camera (0.5 m up)",
    "log_stronger_alike_m": "log of the distance to the nearest sign of a look-alike label "
    "with a stronger track (more detections, then a higher mean score; 0.5-100 m)",
}


def check_model_features(features) -> int:
    """The number of ``features`` a confidence model names, each one of :data:`FEATURES`; a
    ConfigError for an unknown one or none."""
    from signhunter.errors import ConfigError

    unknown = [f for f in features if f not in FEATURES]
    if unknown:
        raise ConfigError(
            f"confidence model: unknown feature {unknown[0]!r}: expected one of "
            + ", ".join(FEATURES)
        )
    if not features:
        raise ConfigError("confidence model: no features")
    return len(features)


def model_inputs(features: pd.DataFrame, names) -> np.ndarray:
    """The columns ``names`` of a cue table as rows by cues (NaN kept: a cue not read); a
    ValueError for a missing column or an infinite value."""
    missing = [f for f in names if f not in features.columns]
    if missing:
        raise ValueError(f"features table lacks {', '.join(missing)}")
    x = features[list(names)].to_numpy(np.float64)
    infinite = np.isinf(x).any(axis=0)
    if infinite.any():
        raise ValueError(f"cue {names[int(np.argmax(infinite))]} is infinite for a sign")
    return x


def sign_features(tracks: pd.DataFrame, signs: pd.DataFrame) -> pd.DataFrame:
    """One row per sign of ``signs`` (same order), one column per name of :data:`FEATURES`.

    ``tracks``: the stitched tracks (``track_id`` = ``sign_id``), with the ``tracks`` columns;
    ``signs``: every sign condensed from them (module docstring).
    """
    if signs.empty:
        return pd.DataFrame({name: pd.Series(dtype=np.float64) for name in FEATURES})
    t = tracks.assign(
        _h=(tracks["y2"] - tracks["y1"]).astype(np.float64),
        _r=np.hypot(tracks["forward_m"], tracks["left_m"]).astype(np.float64),
        _class=_column(tracks, "class_score"),
        _sign=_column(tracks, "sign_score"),
        _aspect=((tracks["x2"] - tracks["x1"]) / (tracks["y2"] - tracks["y1"]).clip(lower=1.0))
        .clip(lower=1e-3)
        .astype(np.float64),
        _lateral=tracks["left_m"].abs().astype(np.float64),
    )
    g = t.groupby("track_id", sort=False)
    per = pd.DataFrame(
        {
            "n": g.size(),
            "mean_score": g["score"].mean(),
            "max_score": g["score"].max(),
            "h": g["_h"].max(),
            "r": g["_r"].min(),
            "class": g["_class"].mean(),
            "sign": g["_sign"].mean(),
            "aspect": g["_aspect"].median(),
            "lateral": g["_lateral"].median(),
        }
    )
    ends = t.groupby(t["segment"].astype(str), sort=False)["frame"].agg(["min", "max"])
    ids = signs["sign_id"].to_numpy(np.int64)
    per = per.reindex(ids)
    if per["n"].isna().any():
        missing = ids[per["n"].isna().to_numpy()][:3].tolist()
        raise ValueError(f"signs {missing} have no detections in the tracks table")
    seg = signs["segment"].astype(str).to_numpy()
    first = ends.reindex(seg)["min"].to_numpy()
    last = ends.reindex(seg)["max"].to_numpy()
    at_end = (signs["first_frame"].to_numpy() <= first) | (signs["last_frame"].to_numpy() >= last)
    out = pd.DataFrame(
        {
            "log_detections": np.log(per["n"].to_numpy(np.float64)),
            "mean_score": per["mean_score"].to_numpy(np.float64),
            "max_score": per["max_score"].to_numpy(np.float64),
            "log_max_height_px": np.log(np.maximum(per["h"].to_numpy(np.float64), 1.0)),
            "log_min_range_m": np.log(np.maximum(per["r"].to_numpy(np.float64), 1.0)),
            "log_nearest_m": np.log(np.clip(nearest_m(signs), 0.5, NEAREST_CAP_M)),
            "at_segment_end": at_end.astype(np.float64),
            "mean_class_score": per["class"].to_numpy(np.float64),
            "mean_sign_score": per["sign"].to_numpy(np.float64),
            "aspect_mismatch": aspect_mismatch(per["aspect"].to_numpy(np.float64), signs["label"]),
            "log_lateral_m": np.log(np.maximum(per["lateral"].to_numpy(np.float64), MIN_LATERAL_M)),
            "log_stronger_alike_m": np.log(np.clip(stronger_alike_m(signs), 0.5, NEAREST_CAP_M)),
        }
    )
    return out[list(FEATURES)]


def _column(tracks: pd.DataFrame, name: str) -> pd.Series:
    """``tracks[name]`` as floats, NaN where it is missing or not finite (a group's mean skips
    them; a group of none is NaN)."""
    if name not in tracks.columns:
        return pd.Series(np.nan, index=tracks.index, dtype=np.float64)
    values = pd.to_numeric(tracks[name], errors="coerce").astype(np.float64)
    return values.where(np.isfinite(values))


def nearest_m(
    signs: pd.DataFrame, among: Callable[[np.ndarray], np.ndarray] | None = None
) -> np.ndarray:
    """Distance from each sign to the nearest other sign of its segment (the cap when alone).
    ``among`` (optional): given one segment's row positions ``idx`` (k of them), a k x k bool
    array of which other signs count for each sign (row); built per segment, so memory grows
    with the largest segment, not the run."""
    out = np.full(len(signs), NEAREST_CAP_M)
    lat = signs["lat"].to_numpy(np.float64)
    lon = signs["lon"].to_numpy(np.float64)
    for _, idx in signs.groupby("segment", sort=False).indices.items():
        if len(idx) < 2:
            continue
        d = haversine_m(lat[idx, None], lon[idx, None], lat[None, idx], lon[None, idx])
        np.fill_diagonal(d, np.inf)
        if among is not None:
            d = np.where(among(idx), d, np.inf)
        out[idx] = np.minimum(d.min(axis=1), NEAREST_CAP_M)
    return out


def stronger_alike_m(signs: pd.DataFrame) -> np.ndarray:
    """Distance from each sign to the nearest sign of its segment whose label looks alike
    (:func:`signhunter.condense.stitch.look_alike`) and whose track is stronger: more
    detections, or as many and a higher mean score (the cap when there is none). A fragment
    of a sign's track, or a second track of one sign, lies near a stronger alike one."""
    from signhunter.condense.stitch import look_alike

    keys = pd.factorize(pd.Series([look_alike(lab) for lab in signs["label"]], dtype=object))[0]
    n = signs["n_detections"].to_numpy(np.float64)
    s = signs["score"].to_numpy(np.float64)

    def stronger_alike(idx: np.ndarray) -> np.ndarray:
        ni, si, ki = n[idx], s[idx], keys[idx]
        stronger = (ni[None, :] > ni[:, None]) | (
            (ni[None, :] == ni[:, None]) & (si[None, :] > si[:, None])
        )
        return stronger & (ki[None, :] == ki[:, None])

    return nearest_m(signs, stronger_alike)


def aspect_mismatch(aspect: np.ndarray, labels: pd.Series) -> np.ndarray:
    """``|log(aspect / catalogue aspect)|`` per sign: a board read as a sign of another shape
    is boxed wider or narrower than that sign; NaN for a label the catalogue does not know
    (the model reads it as the cue's training mean)."""
    known = _catalogue_aspects()
    want = np.array([known.get(str(lab), np.nan) for lab in labels], dtype=np.float64)
    return np.abs(np.log(np.asarray(aspect, np.float64) / want))


@lru_cache(maxsize=1)
def _catalogue_aspects() -> dict[str, float]:
    from signhunter.synth.catalogue import catalogue

    return {c.code: c.aspect for c in catalogue()}
