"""The condense stage: a ``tracks`` table in, a ``signs`` table out (a sign per stitched track,
the doubtful ones dropped)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from signhunter.condense.base import Track
from signhunter.condense.confidence import ConfidenceModel, load_confidence, sign_features
from signhunter.condense.config import CondenseConfig
from signhunter.condense.inventory import (
    INVENTORY_COLUMNS,
    InventoryParams,
    add_inventory,
    load_inventory,
)
from signhunter.condense.label_confidence import load_label_confidence
from signhunter.condense.methods import get_condenser
from signhunter.errors import InputError
from signhunter.geo import haversine_m
from signhunter.metadata import condense_metadata
from signhunter.stages import Progress, StageResult
from signhunter.tables import SIGNS, TRACKS, empty_frame, require_positions, to_arrow, to_pandas

if TYPE_CHECKING:
    from signhunter.condense.confidence_boosted import BoostedConfidence

# beyond the declared ``signs`` columns
EXTRA_COLUMNS = ("max_score", "n_views", "spread_m", "fallback", "confidence") + tuple(
    INVENTORY_COLUMNS
)


@dataclass(frozen=True)
class CondenseSummary:
    """What a condense pass did: its tracks, the signs before and after the filter, and how
    many a geometric method handed to the weighted average (by reason)."""

    method: str
    detections: int
    tracks: int
    signs: int  # before the filter
    dropped: int  # by the filter
    sign_filter: str
    fallbacks: dict[str, int] = field(default_factory=dict)
    # per cue of the confidence model: how many signs it could not be read for (counted as the
    # cue's training mean; condense/cues.py), the cues read for every sign left out
    unread_cues: dict[str, int] = field(default_factory=dict)
    low: int = 0  # low detections (track --high-score) set aside: they place no sign

    @property
    def kept(self) -> int:
        return self.signs - self.dropped


def condense(
    tracks: pd.DataFrame,
    config: CondenseConfig | None = None,
    progress: Progress | None = None,
    source: str = "<tracks>",
    confidence: ConfidenceModel | BoostedConfidence | None = None,
    upstream: dict | None = None,
    inventory: InventoryParams | None = None,
) -> StageResult[CondenseSummary]:
    """The ``condense`` stage: the signs of ``tracks`` (a DataFrame with the ``tracks``
    columns), stitched, condensed, scored and filtered as ``config`` says, with the summary and
    the table's metadata (``upstream``: the tracks' metadata, default ``tracks.attrs``).

    Each sign carries a ``confidence`` (:mod:`signhunter.condense.confidence`; ``confidence``
    or else ``config.confidence_model`` or else the shipped model, loaded before any work).
    ``config.sign_filter`` then keeps: ``confidence``, the signs at least
    ``config.min_confidence`` (None: the model's own threshold); ``count``, the signs of at
    least ``min_detections`` detections or a mean score of ``single_min_score``; ``none``, every
    sign (the paper: one sign per track). The kept signs then get their inventory fields
    (:mod:`signhunter.condense.inventory`: the voted label, side, facing, position covariance,
    post and slot; ``inventory`` or else the shipped parameters). Columns, order and errors as
    :func:`condense_all`; ``progress(done, total)`` counts tracks.
    """
    config = config or CondenseConfig()
    if upstream is None:
        upstream = dict(tracks.attrs.get("signhunter") or {})
    model = confidence or load_confidence(config.confidence_model)  # a bad file fails first
    inventory = inventory or load_inventory()
    label_model = load_label_confidence(config.label_model)
    stitched, signs = condense_all(tracks, config, progress, source, inventory)
    n_tracks = int(pd.unique(tracks["track_id"]).size) if len(tracks) else 0
    keep = np.ones(len(signs), dtype=bool)
    unread: dict[str, int] = {}
    if not signs.empty:
        features = sign_features(stitched, signs)
        missing = features[list(model.features)].isna().sum()
        unread = {str(k): int(v) for k, v in missing.items() if v}
        signs["confidence"] = model.predict(features).astype(np.float32)
        if config.sign_filter == "confidence":
            cut = model.threshold if config.min_confidence is None else config.min_confidence
            keep = signs["confidence"].to_numpy() >= cut
        elif config.sign_filter == "count":
            keep = (signs["n_detections"].to_numpy() >= config.min_detections) | (
                signs["score"].to_numpy() >= config.single_min_score
            )
    kept = add_inventory(
        stitched, signs[keep].reset_index(drop=True), inventory, config, label_model
    )
    summary = CondenseSummary(
        low=int(low_rows(tracks).sum()),
        method=config.method,
        detections=len(tracks),
        tracks=n_tracks,
        signs=len(signs),
        dropped=int((~keep).sum()),
        sign_filter=config.sign_filter,
        fallbacks=fallback_counts(kept),
        unread_cues=unread,
    )
    return StageResult("condense", kept, summary, condense_metadata(upstream, config, source))


def condense_all(
    tracks: pd.DataFrame,
    config: CondenseConfig | None = None,
    progress: Progress | None = None,
    source: str = "<tracks>",
    inventory: InventoryParams | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(stitched tracks, signs)``: one sign per track after stitching, none dropped.

    ``sign_id`` is the (stitched) ``track_id``; ``score`` is the MEAN detection score of the
    track (``max_score`` beside it); ``spread_m`` the RMS Haversine distance of the track's own
    detection positions from the sign; ``n_views`` the number of distinct frames; ``fallback``
    the reason a geometric method fell back to the weighted average ("" when it did not).
    Rows are ordered by segment, first frame and sign id. ``progress(done, total)`` is called
    after each track; ``inventory``: the ray model of stitching's gate (None: the shipped
    parameters). Low detections (``low`` true: ``track --high-score``) are set aside: on the
    validation worlds they pulled positions off (a passing sign's last box cut by the image's
    edge, a far sign's first) and told the confidence nothing the other detections did not
    (docs/results.md, "Low detections that continue a track"), so a sign is what its track's
    high detections say. Raises :class:`SchemaError` for a malformed table and
    :class:`InputError` for a track spread over several segments (both naming ``source``).
    """
    config = config or CondenseConfig()
    method = get_condenser(config.method)
    tracks = to_pandas(to_arrow(tracks, TRACKS, source))
    tracks = tracks[~low_rows(tracks)]
    require_positions(tracks, "condense", source)
    if tracks.empty:
        return tracks, _empty_signs()
    from signhunter.condense.stitch import stitch_tracks

    tracks, _ = stitch_tracks(tracks, config, inventory)
    rows = []
    groups = tracks.groupby("track_id", sort=True)
    for track_id, group in groups:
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
            progress(len(rows), groups.ngroups)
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


def summary_note(summary: CondenseSummary) -> str:
    """What a condense pass set aside, for a closing line: the signs a geometric method handed
    to the weighted average, the signs the filter dropped, the confidence cues it could not
    read (each ``"; ..."``; empty when there is nothing to say)."""
    note = ""
    if summary.fallbacks:
        note = (
            f"; {sum(summary.fallbacks.values())} fell back to weighted ("
            + ", ".join(f"{n} {why}" for why, n in summary.fallbacks.items())
            + ")"
        )
    if summary.low:
        note += f"; {summary.low} low detection(s) set aside (they only continued tracks)"
    if summary.dropped:
        note += (
            f"; {summary.dropped} of {summary.signs} dropped by the {summary.sign_filter} filter"
        )
    if summary.unread_cues:
        note += "; confidence cues not read, counted as their mean: " + ", ".join(
            f"{cue} for {n} of {summary.signs}" for cue, n in summary.unread_cues.items()
        )
    return note


def low_rows(tracks: pd.DataFrame) -> np.ndarray:
    """Which rows of a tracks table are low detections (``track --high-score``: they only
    continued a track); none where the table has no ``low`` column."""
    if "low" not in tracks.columns:
        return np.zeros(len(tracks), dtype=bool)
    return tracks["low"].fillna(False).to_numpy(bool)


def fallback_counts(signs: pd.DataFrame) -> dict[str, int]:
    """How many signs fell back, by reason (for summaries)."""
    if "fallback" not in signs.columns or signs.empty:
        return {}
    reasons = signs["fallback"][signs["fallback"].astype(str) != ""]
    return {str(k): int(v) for k, v in reasons.value_counts().sort_index().items()}
