"""The condense stage: a ``tracks`` table in, a ``signs`` table out (a sign per stitched track,
the doubtful ones dropped)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from signhunter.condense.base import Track
from signhunter.condense.confidence import ConfidenceModel, load_confidence, sign_features
from signhunter.condense.config import CondenseConfig
from signhunter.condense.methods import get_condenser
from signhunter.errors import InputError
from signhunter.geo import haversine_m
from signhunter.tables import SIGNS, TRACKS, empty_frame, require_positions, to_arrow, to_pandas

# beyond the declared ``signs`` columns
EXTRA_COLUMNS = ("max_score", "n_views", "spread_m", "fallback", "confidence")


def condense(
    tracks: pd.DataFrame,
    config: CondenseConfig | None = None,
    progress: Callable[[int], None] | None = None,
    source: str = "<tracks>",
    confidence: ConfidenceModel | None = None,
    stats: dict | None = None,
) -> pd.DataFrame:
    """The signs of ``tracks`` (a DataFrame with the ``tracks`` columns): stitched, condensed,
    scored and filtered as ``config`` says.

    Each sign carries a ``confidence`` (:mod:`signhunter.condense.confidence`; ``confidence``
    or else ``config.confidence_model`` or else the shipped model). ``config.sign_filter``
    then keeps: ``confidence``, the signs at least ``config.min_confidence`` (None: the model's
    own threshold); ``count``, the signs of at least ``min_detections`` detections or a mean
    score of ``single_min_score``; ``none``, every sign (the paper: one sign per track).
    Columns, order and errors as :func:`condense_all`. ``stats``, when given, is filled with
    ``tracks``, ``signs`` (before the filter) and ``dropped`` (by it), for summaries.
    """
    config = config or CondenseConfig()
    stitched, signs = condense_all(tracks, config, progress, source)
    if stats is not None:
        n_tracks = int(pd.unique(tracks["track_id"]).size) if len(tracks) else 0
        stats.update({"tracks": n_tracks, "signs": len(signs), "dropped": 0})
    if signs.empty:
        return signs
    model = confidence or load_confidence(config.confidence_model)
    signs["confidence"] = model.predict(sign_features(stitched, signs)).astype(np.float32)
    if config.sign_filter == "confidence":
        cut = model.threshold if config.min_confidence is None else config.min_confidence
        keep = signs["confidence"].to_numpy() >= cut
    elif config.sign_filter == "count":
        keep = (signs["n_detections"].to_numpy() >= config.min_detections) | (
            signs["score"].to_numpy() >= config.single_min_score
        )
    else:
        keep = np.ones(len(signs), dtype=bool)
    if stats is not None:
        stats["dropped"] = int((~keep).sum())
    return signs[keep].reset_index(drop=True)


def condense_all(
    tracks: pd.DataFrame,
    config: CondenseConfig | None = None,
    progress: Callable[[int], None] | None = None,
    source: str = "<tracks>",
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(stitched tracks, signs)``: one sign per track after stitching, none dropped.

    ``sign_id`` is the (stitched) ``track_id``; ``score`` is the MEAN detection score of the
    track (``max_score`` beside it); ``spread_m`` the RMS Haversine distance of the track's own
    detection positions from the sign; ``n_views`` the number of distinct frames; ``fallback``
    the reason a geometric method fell back to the weighted average ("" when it did not).
    Rows are ordered by segment, first frame and sign id. ``progress(n)`` is called after each
    batch of ``n`` tracks. Raises :class:`SchemaError` for a malformed table and
    :class:`InputError` for a track spread over several segments (both naming ``source``).
    """
    config = config or CondenseConfig()
    method = get_condenser(config.method)
    tracks = to_pandas(to_arrow(tracks, TRACKS, source))
    require_positions(tracks, "condense", source)
    if tracks.empty:
        return tracks, _empty_signs()
    from signhunter.condense.stitch import stitch_tracks

    tracks, _ = stitch_tracks(tracks, config)
    rows = []
    for track_id, group in tracks.groupby("track_id", sort=True):
        segments = pd.unique(group["segment"])
        if len(segments) != 1:
            shown = ", ".join(map(repr, sorted(map(str, segments))[:3]))
            raise InputError(
                f"track {int(track_id)} spans segments {shown}; a track must lie in one segment",
                source,
            )
        track = Track.from_frame(int(track_id), str(segments[0]), group)
        est = method.estimate(track, config)
        spread = haversine_m(track.lat, track.lon, est.lat, est.lon)
        rows.append(
            {
                "sign_id": track.track_id,
                "segment": track.segment,
                "label": est.label,
                "lat": est.lat,
                "lon": est.lon,
                "score": float(track.score.mean()),
                "n_detections": len(track),
                "first_frame": int(track.frame.min()),
                "last_frame": int(track.frame.max()),
                "method": method.name,
                "max_score": float(track.score.max()),
                "n_views": track.n_views,
                "spread_m": float(np.sqrt(np.mean(spread**2))),
                "fallback": est.fallback,
            }
        )
        if progress is not None:
            progress(1)
    out = pd.DataFrame(rows).sort_values(["segment", "first_frame", "sign_id"], kind="stable")
    out = out.reset_index(drop=True)
    out = out.astype(
        {
            "sign_id": np.int64,
            "score": np.float32,
            "max_score": np.float32,
            "n_detections": np.int32,
            "first_frame": np.int32,
            "last_frame": np.int32,
            "n_views": np.int32,
        }
    )
    return tracks, out


def _empty_signs() -> pd.DataFrame:
    out = empty_frame(SIGNS)
    out["max_score"] = pd.Series(dtype=np.float32)
    out["n_views"] = pd.Series(dtype=np.int32)
    out["spread_m"] = pd.Series(dtype=np.float64)
    out["fallback"] = pd.Series(dtype=object)
    out["confidence"] = pd.Series(dtype=np.float32)
    return out


def fallback_counts(signs: pd.DataFrame) -> dict[str, int]:
    """How many signs fell back, by reason (for summaries)."""
    if "fallback" not in signs.columns or signs.empty:
        return {}
    reasons = signs["fallback"][signs["fallback"].astype(str) != ""]
    return {str(k): int(v) for k, v in reasons.value_counts().sort_index().items()}
