"""The condense stage: a ``tracks`` table in, a ``signs`` table out (one sign per track)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from signhunter.condense.base import Track, get_condenser
from signhunter.condense.config import CondenseConfig
from signhunter.errors import InputError
from signhunter.geo import haversine_m
from signhunter.tables import SIGNS, TRACKS, empty_frame, to_arrow, to_pandas

# beyond the declared ``signs`` columns
EXTRA_COLUMNS = ("max_score", "n_views", "spread_m", "fallback")


def condense(
    tracks: pd.DataFrame,
    config: CondenseConfig | None = None,
    progress: Callable[[int], None] | None = None,
    source: str = "<tracks>",
) -> pd.DataFrame:
    """One sign per track of ``tracks`` (a DataFrame with the ``tracks`` columns).

    ``sign_id`` is the ``track_id``; ``score`` is the MEAN detection score of the track
    (``max_score`` beside it); ``spread_m`` the RMS Haversine distance of the track's own
    detection positions from the sign; ``n_views`` the number of distinct frames; ``fallback``
    the reason a geometric method fell back to the weighted average ("" when it did not).
    Rows are ordered by segment, first frame and sign id. ``progress(n)`` is called after each
    batch of ``n`` tracks. Raises :class:`SchemaError` for a malformed table and
    :class:`InputError` for a track spread over several segments (both naming ``source``).
    """
    config = config or CondenseConfig()
    method = get_condenser(config.method)
    tracks = to_pandas(to_arrow(tracks, TRACKS, source))
    if tracks.empty:
        return _empty_signs()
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
        if len(track) < config.min_detections and track.score.mean() < config.single_min_score:
            if progress is not None:
                progress(1)
            continue  # too few sightings of too doubtful a box (CondenseConfig)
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
    if not rows:
        return _empty_signs()
    out = pd.DataFrame(rows).sort_values(["segment", "first_frame", "sign_id"], kind="stable")
    out = out.reset_index(drop=True)
    return out.astype(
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


def _empty_signs() -> pd.DataFrame:
    out = empty_frame(SIGNS)
    out["max_score"] = pd.Series(dtype=np.float32)
    out["n_views"] = pd.Series(dtype=np.int32)
    out["spread_m"] = pd.Series(dtype=np.float64)
    out["fallback"] = pd.Series(dtype=object)
    return out


def fallback_counts(signs: pd.DataFrame) -> dict[str, int]:
    """How many signs fell back, by reason (for summaries)."""
    if "fallback" not in signs.columns or signs.empty:
        return {}
    reasons = signs["fallback"][signs["fallback"].astype(str) != ""]
    return {str(k): int(v) for k, v in reasons.value_counts().sort_index().items()}
