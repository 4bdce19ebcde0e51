"""Whether the other survey saw a sign it did not map: its sightings at the sign's place.

A sign is ``removed`` when the new survey mapped nothing that pairs with it. But a survey maps
a sign only when its track passes the sign filter and its label and place agree: a sign seen
in one frame or two, read with a neighbouring code, whose track was split, or whose boxes all
scored under the detection cut, is in that survey's *sightings* and not in its map. The
sightings are a survey's detections down to ``evidence_score`` (``det_score x sign_score``,
what ``detect``'s cut reads): ``run`` writes them beside the detections (``sightings.parquet``,
every box down to its ``sightings_threshold``), and a table detected at the usual cut serves
where there is none.

* A sign left without a partner (removed or added) is ``unconfirmed`` where the other survey's
  sightings hold at least ``evidence_frames`` frames with a box of a look-alike label (one MUTCD
  series, and one shape and colours where the sign catalogue knows both codes:
  :func:`look_alike`) within ``evidence_m`` of its place (after the road's survey offset).
* A replacement (old label A, new label B at one place, of different looks) is a claim that A
  is gone and B is new: where the new survey's sightings hold A's look at the old sign's place,
  or the old survey's hold B's look at the new sign's place, the two signs are most likely two
  signs of one post each survey mapped one of. The pair is split (:func:`split_replacements`)
  and each of its signs is judged as a sign without a partner: the one the other survey saw is
  unconfirmed, the other removed (added) where that survey's camera passed it. A and B of one
  look (a speed limit replaced by another) are not tested: each survey's own boxes of its sign
  have the other's look.

Like ``unsurveyed``, ``unconfirmed`` makes no claim (docs/changes.md, "Seen again").
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from signhunter.changes.config import UNCONFIRMED
from signhunter.condense.stitch import look_alike
from signhunter.geo import haversine_m, shifted

DETECTION_COLUMNS = ("segment", "frame", "label", "lat", "lon")
# the columns of a changes row that belong to one of its two signs, and those of the pair
_SIDE_COLUMNS = ("sign_id", "label", "lat", "lon", "segment")
_PAIR_COLUMNS = ("distance_m", "d2", "east_m", "north_m", "sigma_m", "fused_lat", "fused_lon")


def sightings_of(detections: pd.DataFrame, min_score: float = 0.0) -> pd.DataFrame:
    """The columns :func:`seen_again` needs, rows with a position and scoring at least
    ``min_score`` (``det_score x sign_score``, or ``score`` of a one-stage table; a table with
    neither is taken whole), each label's look (:func:`look_alike`) and each row's road."""
    from signhunter.detect.stage import sign_here_score

    rows = detections
    if min_score > 0 and ({"det_score", "score"} & set(detections.columns)):
        rows = detections[sign_here_score(detections).to_numpy(np.float64) >= min_score]
    out = rows[list(DETECTION_COLUMNS)].dropna(subset=["lat", "lon"]).copy()
    out["look"] = [look_alike(x) for x in out["label"].astype(str)]
    out["road"] = [_road(x) for x in out["segment"]]
    return out.reset_index(drop=True)


def evidence_cut(detections: pd.DataFrame, min_score: float) -> float:
    """The least score a box of ``detections`` read as evidence has: ``min_score``, or the
    table's own detection cut (its metadata's ``score_threshold``) where that is higher."""
    meta = detections.attrs.get("signhunter", {}) or {}
    try:
        own = float(meta.get("score_threshold", 0.0))
    except (TypeError, ValueError):
        own = 0.0
    return max(float(min_score), own)


def seen_again(
    lat: np.ndarray,
    lon: np.ndarray,
    labels,
    sightings: pd.DataFrame,
    radius_m: float,
    min_frames: int,
) -> np.ndarray:
    """Per place: whether ``sightings`` (:func:`sightings_of`, one road's) hold detections of
    a label alike the place's within ``radius_m`` in at least ``min_frames`` distinct frames."""
    lat, lon = np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)
    out = np.zeros(len(lat), dtype=bool)
    if not len(lat) or sightings.empty or radius_m <= 0:
        return out
    s_lat = sightings["lat"].to_numpy(np.float64)
    s_lon = sightings["lon"].to_numpy(np.float64)
    looks = sightings["look"].tolist()
    frames = sightings["frame"].to_numpy(np.int64)
    for i, label in enumerate(labels):
        mine = look_alike(str(label))
        alike = np.fromiter((k == mine for k in looks), dtype=bool, count=len(looks))
        near = (haversine_m(s_lat, s_lon, lat[i], lon[i]) <= radius_m) & alike
        out[i] = len(np.unique(frames[near])) >= min_frames
    return out


def survey_sightings(old_detections, new_detections, config) -> dict[str, pd.DataFrame]:
    """``{"old": ..., "new": ...}``: each given survey's boxes as :func:`sightings_of` reads
    them down to ``config.evidence_score`` (a survey without a table is left out)."""
    return {
        side: sightings_of(dets, config.evidence_score)
        for side, dets in (("old", old_detections), ("new", new_detections))
        if dets is not None
    }


def split_replacements(table, seen: dict, shifts: dict, config) -> pd.DataFrame:
    """The changes table with each replacement the sightings undo (module docstring) split
    into its two signs, the old one ``removed`` where the pair was and the new one ``added``
    after it, for the tests of unpaired signs to judge (coverage, :func:`confirm_unpaired`).
    ``seen``: :func:`survey_sightings`; ``shifts``: road -> the survey offset (new minus old,
    ``east_m``/``north_m``); ``config``: a ``ChangesConfig``."""
    if table.empty or config.evidence_m <= 0:
        return table
    split = np.zeros(len(table), dtype=bool)
    # a replacement by a code of the same look (R2-1 by R2-2, a speed limit by another) cannot
    # be told from the sightings: each survey's own boxes of its sign have the other's look
    looks_apart = np.array(
        [
            look_alike(str(a)) != look_alike(str(b))
            for a, b in zip(table["old_label"], table["new_label"], strict=True)
        ],
        dtype=bool,
    )
    pairs = (table["change"] == "replaced").to_numpy() & looks_apart
    for road in sorted(set(table.loc[pairs, "segment"])):
        rows = pairs & (table["segment"] == road).to_numpy()
        shift = shifts.get(road, {"east_m": 0.0, "north_m": 0.0})
        # the old label in the new survey at the old place, the new label in the old survey
        for side, other, sign in (("old", "new", +1.0), ("new", "old", -1.0)):
            if other in seen:
                split[rows] |= _seen(table, rows, side, seen[other], road, shift, sign, config)
    return _split(table, split) if split.any() else table


def confirm_unpaired(table, seen: dict, shifts: dict, config) -> None:
    """Call each removed (added) sign ``unconfirmed`` in place where the new (old) survey's
    sightings saw its look at its place (module docstring; arguments as
    :func:`split_replacements`)."""
    if table.empty or config.evidence_m <= 0:
        return
    for road in sorted(set(table["segment"])):
        shift = shifts.get(road, {"east_m": 0.0, "north_m": 0.0})
        on_road = (table["segment"] == road).to_numpy()
        for change, side, other, sign in (
            ("removed", "old", "new", +1.0),
            ("added", "new", "old", -1.0),
        ):
            if other not in seen:
                continue
            rows = on_road & (table["change"] == change).to_numpy()
            hit = _seen(table, rows, side, seen[other], road, shift, sign, config)
            table.loc[table.index[rows][hit], "change"] = UNCONFIRMED


def _seen(table, rows, side, sightings, road, shift, sign, config) -> np.ndarray:
    """For the ``rows`` (a mask) of one road: whether ``sightings`` (the other survey's) saw
    their ``side`` sign's look at its place, moved by ``sign`` x the road's offset."""
    if not rows.any():
        return np.zeros(0, dtype=bool)
    mine = sightings[sightings["road"] == road]
    lat, lon = shifted(
        table.loc[rows, f"{side}_lat"].to_numpy(np.float64),
        table.loc[rows, f"{side}_lon"].to_numpy(np.float64),
        sign * shift["east_m"],
        sign * shift["north_m"],
    )
    labels = table.loc[rows, f"{side}_label"].astype(str).to_numpy()
    return seen_again(lat, lon, labels, mine, config.evidence_m, config.evidence_frames)


def _road(segment) -> str:
    from signhunter.changes.stage import road_of

    return road_of(segment)


def _split(table: pd.DataFrame, split: np.ndarray) -> pd.DataFrame:
    """Each row of ``split`` (a pair) as two rows: its old sign removed, then its new one
    added."""
    rows = []
    for k, rec in enumerate(table.to_dict("records")):
        if not split[k]:
            rows.append(rec)
            continue
        for side, gone, change in (("old", "new", "removed"), ("new", "old", "added")):
            one = dict(rec, change=change, lat=rec[f"{side}_lat"], lon=rec[f"{side}_lon"])
            one.update({f"{gone}_{c}": None for c in _SIDE_COLUMNS})
            one.update({c: np.nan for c in _PAIR_COLUMNS})
            rows.append(one)
    return pd.DataFrame(rows, columns=table.columns)
