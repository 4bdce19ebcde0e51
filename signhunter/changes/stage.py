"""The changes stage: two ``signs`` tables of the same roads in, a ``changes`` table out.

Roads pair by name: a segment's road is its name without a leading year folder
(``2013/seg_000`` and ``seg_000`` are the road ``seg_000``; :func:`road_of`), which is what
``synth --years`` writes (``OUT/<year>/seg_000``) and what a run over one year's folder calls
its segments. A table's roads are those of its rows and those its metadata says were surveyed
(detect's ``segments``), so a road where a survey found no sign still counts as surveyed: its
old signs are removed. Signs of different roads are never paired; a road in only one survey is
left out (named in the summary), and two surveys without a road in common are an error.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.changes.config import CHANGE_TYPES, NO_CLAIM, UNCONFIRMED, UNSURVEYED, ChangesConfig
from signhunter.changes.coverage import covered
from signhunter.changes.evidence import (
    confirm_unpaired,
    evidence_cut,
    split_replacements,
    survey_sightings,
)
from signhunter.changes.pairing import COV_COLUMNS, SOURCES, pair_road, sign_covariances
from signhunter.errors import InputError
from signhunter.geo import HAVERSINE_R, haversine_m, shifted
from signhunter.schema import CHANGES
from signhunter.stages import StageResult
from signhunter.tables import SIGNS, to_arrow, to_pandas

_YEAR = re.compile(r"^(\d{4})$")
# beyond the declared columns: the segment names in each survey, the aligned displacement
# (metres east/north), the combined per-axis sigma of a pair and, for an unchanged sign, the
# position both surveys give it together (:func:`fused_position`)
EXTRA_COLUMNS = (
    "old_segment",
    "new_segment",
    "east_m",
    "north_m",
    "sigma_m",
    "fused_lat",
    "fused_lon",
)


def road_of(segment: str) -> str:
    """The road of a segment name: without a leading ``<year>/`` folder."""
    head, _, rest = str(segment).partition("/")
    return rest if rest and _YEAR.match(head) else str(segment)


def survey_year(signs: pd.DataFrame) -> int | None:
    """The survey's year where its segment names or folders say it (``2013/seg_000``, or a
    segment folder inside a folder named ``2013``), else None; None when they disagree."""
    years = set()
    for seg in map(str, signs["segment"]) if len(signs) else ():
        head = seg.partition("/")[0]
        if "/" in seg and _YEAR.match(head):
            years.add(int(head))
    for folder in (signs.attrs.get("signhunter", {}).get("segments") or {}).values():
        if isinstance(folder, str) and _YEAR.match(Path(folder).parent.name):
            years.add(int(Path(folder).parent.name))
    return years.pop() if len(years) == 1 else None


def _roads(signs: pd.DataFrame) -> dict[str, set[str]]:
    """road -> its segment names, from the rows and the metadata's surveyed segments."""
    names = set(map(str, signs["segment"])) if len(signs) else set()
    names |= set((signs.attrs.get("signhunter", {}).get("segments") or {}).keys())
    out: dict[str, set[str]] = {}
    for n in names:
        out.setdefault(road_of(n), set()).add(n)
    return out


@dataclass
class ChangesSummary:
    """What the changes stage found (its command's closing lines)."""

    counts: dict[str, int]
    roads: list[str]
    roads_only_old: list[str] = field(default_factory=list)
    roads_only_new: list[str] = field(default_factory=list)
    uncertainty: dict[str, int] = field(default_factory=dict)  # signs per covariance source
    missing_columns: list[str] = field(default_factory=list)  # covariance columns absent
    shifts: dict[str, dict] = field(default_factory=dict)  # road -> east_m, north_m, pairs
    coverage: list[str] = field(default_factory=list)  # the surveys whose cameras were given
    # survey (old/new) -> the least det_score x sign_score of the boxes its evidence read
    evidence: dict[str, float] = field(default_factory=dict)
    old_year: int | None = None
    new_year: int | None = None
    level: float = 0.99
    threshold: float = 9.21

    @property
    def fallback(self) -> bool:
        """Whether any sign's uncertainty came from anything but its own covariance."""
        return any(n for k, n in self.uncertainty.items() if k != SOURCES[0])


def fused_position(o, n, cov_o: np.ndarray, cov_n: np.ndarray) -> tuple[float, float]:
    """Where two surveys put one unchanged sign together: the mean of the two positions, each
    weighted by the inverse of its covariance (east/north m^2).

    The surveys' own positions are used, not the aligned one: each year's GPS error is its
    own, so the two are independent measurements of the sign and their mean is better than
    either (docs/changes.md, "Two surveys, one position"); the alignment only says how far the
    two disagree.
    """
    lat0, lon0 = float(o["lat"]), float(o["lon"])
    k = HAVERSINE_R * np.cos(np.radians(lat0))
    x_n = np.array(
        [
            np.radians((float(n["lon"]) - lon0 + 180.0) % 360.0 - 180.0) * k,
            np.radians(float(n["lat"]) - lat0) * HAVERSINE_R,
        ]
    )
    w_o, w_n = np.linalg.inv(cov_o), np.linalg.inv(cov_n)
    e, north = np.linalg.solve(w_o + w_n, w_n @ x_n)
    lat = lat0 + np.degrees(north / HAVERSINE_R)
    lon = (lon0 + np.degrees(e / k) + 180.0) % 360.0 - 180.0
    return float(lat), float(lon)


def _row(
    road,
    change,
    o=None,
    n=None,
    d2=np.nan,
    disp=(np.nan, np.nan),
    sigma=np.nan,
    shift=(0, 0),
    fused=(np.nan, np.nan),
):
    lat = n["lat"] if n is not None else o["lat"]
    lon = n["lon"] if n is not None else o["lon"]
    if np.isfinite(fused[0]):  # an unchanged sign: mapped where both surveys put it
        lat, lon = fused
    dist = np.nan
    if o is not None and n is not None:  # Haversine, to the new position less the road's shift
        a_lat, a_lon = shifted(n["lat"], n["lon"], -shift[0], -shift[1])
        dist = float(haversine_m(o["lat"], o["lon"], a_lat, a_lon))
    return {
        "segment": road,
        "change": change,
        "old_sign_id": None if o is None else int(o["sign_id"]),
        "new_sign_id": None if n is None else int(n["sign_id"]),
        "old_label": None if o is None else str(o["label"]),
        "new_label": None if n is None else str(n["label"]),
        "old_lat": np.nan if o is None else float(o["lat"]),
        "old_lon": np.nan if o is None else float(o["lon"]),
        "new_lat": np.nan if n is None else float(n["lat"]),
        "new_lon": np.nan if n is None else float(n["lon"]),
        "lat": float(lat),
        "lon": float(lon),
        "distance_m": dist,
        "d2": float(d2),
        "old_segment": None if o is None else str(o["segment"]),
        "new_segment": None if n is None else str(n["segment"]),
        "east_m": float(disp[0]),
        "north_m": float(disp[1]),
        "sigma_m": float(sigma),
        "fused_lat": float(fused[0]),
        "fused_lon": float(fused[1]),
    }


def _frame(rows: list[dict]) -> pd.DataFrame:
    df = pd.DataFrame(rows, columns=CHANGES.names + list(EXTRA_COLUMNS))
    for c in ("old_sign_id", "new_sign_id"):
        df[c] = df[c].astype("Int64")
    for c in ("old_lat", "old_lon", "new_lat", "new_lon", "lat", "lon", "distance_m", "d2"):
        df[c] = df[c].astype(np.float64)
    for c in ("east_m", "north_m", "sigma_m", "fused_lat", "fused_lon"):
        df[c] = df[c].astype(np.float64)
    for c in ("segment", "change", "old_label", "new_label", "old_segment", "new_segment"):
        df[c] = df[c].astype(object)
    return df


def changes_metadata(config: ChangesConfig, summary: ChangesSummary, old: str, new: str) -> dict:
    """The changes table's: the settings used, both sources and their years."""
    return {
        "stage": "changes",
        "changes": {
            "level": config.level,
            "threshold": summary.threshold,
            "sigma_m": config.sigma_m,
            "floor_m": config.floor_m,
            "gate_m": config.gate_m,
            "facing_gate_deg": config.facing_gate_deg,
            "align": config.align,
            "min_align_pairs": config.min_align_pairs,
            "min_label_score": config.min_label_score,
            "label_trust": config.label_trust,
            "look_alike_changes": config.look_alike_changes,
            "coverage_m": config.coverage_m,
            "evidence_m": config.evidence_m,
            "evidence_frames": config.evidence_frames,
            "evidence_score": config.evidence_score,
            "min_claim_confidence": config.min_claim_confidence,
        },
        "old_source": old,
        "new_source": new,
        "old_year": summary.old_year,
        "new_year": summary.new_year,
        "uncertainty": summary.uncertainty,
    }


def detect_changes(
    old: pd.DataFrame,
    new: pd.DataFrame,
    config: ChangesConfig | None = None,
    old_source: str = "<old signs>",
    new_source: str = "<new signs>",
    old_cameras: pd.DataFrame | None = None,
    new_cameras: pd.DataFrame | None = None,
    old_detections: pd.DataFrame | None = None,
    new_detections: pd.DataFrame | None = None,
) -> StageResult[ChangesSummary]:
    """Pair ``old`` and ``new`` (``signs`` tables of two surveys) road by road and classify
    every sign (module docstring, :mod:`signhunter.changes.pairing`). Rows: per road (sorted),
    the pairs in old order (a replacement the sightings undo as its old sign, then its new
    one: :func:`~signhunter.changes.evidence.split_replacements`), then the removed, then the
    added signs. Raises
    :class:`SchemaError` for a table without the ``signs`` columns and :class:`InputError` when
    the two share no road.

    ``old_cameras`` / ``new_cameras`` (:func:`~signhunter.changes.coverage.cameras_of` a
    survey's detections): where given for a road, a sign left unpaired is ``unsurveyed`` when
    the other survey never had its place in view (:mod:`signhunter.changes.coverage`).
    ``old_detections`` / ``new_detections`` (a survey's detections table): with
    ``config.evidence_m`` > 0, a sign left unpaired that the other survey detected at its place
    is ``unconfirmed`` (:mod:`signhunter.changes.evidence`)."""
    config = config or ChangesConfig()
    tables = []
    for df, src in ((old, old_source), (new, new_source)):
        attrs = dict(df.attrs)
        out = to_pandas(to_arrow(df, SIGNS, src))
        out.attrs = attrs
        tables.append(out)
    old, new = tables
    roads_old, roads_new = _roads(old), _roads(new)
    common = sorted(set(roads_old) & set(roads_new))
    if not common:
        raise InputError(
            f"no road in common with {new_source} (a road is a segment name without its year "
            f"folder): {_names(roads_old)} against {_names(roads_new)}",
            old_source,
        )
    cov_old, src_old = sign_covariances(old, config.sigma_m, config.floor_m)
    cov_new, src_new = sign_covariances(new, config.sigma_m, config.floor_m)
    summary = ChangesSummary(
        counts=dict.fromkeys((*CHANGE_TYPES, *NO_CLAIM), 0),
        roads=common,
        roads_only_old=sorted(set(roads_old) - set(roads_new)),
        roads_only_new=sorted(set(roads_new) - set(roads_old)),
        missing_columns=[c for c in COV_COLUMNS if c not in old.columns or c not in new.columns],
        old_year=survey_year(old),
        new_year=survey_year(new),
        level=config.level,
        threshold=config.threshold,
    )
    road_o = np.array([road_of(s) for s in old["segment"]], dtype=object)
    road_n = np.array([road_of(s) for s in new["segment"]], dtype=object)
    used = np.concatenate([src_old[np.isin(road_o, common)], src_new[np.isin(road_n, common)]])
    summary.uncertainty = {k: int((used == k).sum()) for k in SOURCES}
    rows: list[dict] = []
    for road in common:
        io, jn = np.flatnonzero(road_o == road), np.flatnonzero(road_n == road)
        o, n = old.iloc[io].reset_index(drop=True), new.iloc[jn].reset_index(drop=True)
        p = pair_road(o, n, cov_old[io], cov_new[jn], config)
        if p.align_pairs:
            summary.shifts[road] = {
                "east_m": p.shift[0],
                "north_m": p.shift[1],
                "pairs": p.align_pairs,
            }
        for k, (i, j) in enumerate(zip(p.rows, p.cols, strict=True)):
            fused = (np.nan, np.nan)
            if p.change[k] == "unchanged":
                fused = fused_position(o.iloc[i], n.iloc[j], cov_old[io[i]], cov_new[jn[j]])
            rows.append(
                _row(
                    road,
                    p.change[k],
                    o.iloc[i],
                    n.iloc[j],
                    p.d2[k],
                    p.displacement[k],
                    p.sigma_m[k],
                    p.shift,
                    fused,
                )
            )
        rows += [
            _row(road, "removed", o=o.iloc[i]) for i in sorted(set(range(len(o))) - set(p.rows))
        ]
        rows += [_row(road, "added", n=n.iloc[j]) for j in sorted(set(range(len(n))) - set(p.cols))]
    seen = survey_sightings(old_detections, new_detections, config) if config.evidence_m else {}
    evidence = (seen, summary.shifts, config)
    table = _frame(rows)
    split = split_replacements(table, *evidence)
    if split is not table:  # a replacement split in two: its rows typed as the others
        table = _frame(split.to_dict("records"))
    _coverage(table, "removed", "old", new_cameras, config.coverage_m)
    _coverage(table, "added", "new", old_cameras, config.coverage_m)
    confirm_unpaired(table, *evidence)
    _doubtful(table, "removed", "old", old, config.min_claim_confidence)
    _doubtful(table, "added", "new", new, config.min_claim_confidence)
    summary.coverage = [k for k, c in (("old", old_cameras), ("new", new_cameras)) if c is not None]
    if config.evidence_m > 0:
        summary.evidence = {
            k: evidence_cut(d, config.evidence_score)
            for k, d in (("old", old_detections), ("new", new_detections))
            if d is not None
        }
    for k in (*CHANGE_TYPES, *NO_CLAIM):
        summary.counts[k] = int((table["change"] == k).sum())
    meta = changes_metadata(config, summary, old_source, new_source)
    return StageResult("changes", table, summary, meta)


def _coverage(table, change, side, cameras, ahead_m) -> None:
    """Call ``change`` rows (removed or added) unsurveyed where the other survey's ``cameras``
    (of the row's road; roads without any are not tested) never had the sign in view."""
    if cameras is None or table.empty:
        return
    roads = np.array([road_of(s) for s in cameras["segment"]], dtype=object)
    for road in sorted(set(table["segment"])):
        cams = cameras[roads == road]
        rows = table.index[(table["segment"] == road) & (table["change"] == change)]
        if cams.empty or not len(rows):
            continue
        seen = covered(
            table.loc[rows, f"{side}_lat"], table.loc[rows, f"{side}_lon"], cams, ahead_m
        )
        table.loc[rows[~seen], "change"] = UNSURVEYED


def _doubtful(table, change, side, signs, min_confidence: float) -> None:
    """Call ``change`` rows (removed or added) unconfirmed where the sign's own ``confidence``
    (its survey's ``signs`` table) is under ``min_confidence``."""
    if min_confidence <= 0 or table.empty or "confidence" not in signs.columns:
        return
    ids_all = signs["sign_id"].astype(np.int64)
    conf = dict(zip(ids_all, signs["confidence"].astype(float), strict=True))
    rows = table.index[table["change"] == change]
    ids = table.loc[rows, f"{side}_sign_id"]
    low = np.array([conf.get(int(i), np.nan) < min_confidence for i in ids], dtype=bool)
    table.loc[rows[low], "change"] = UNCONFIRMED


def _names(roads: dict, limit: int = 4) -> str:
    names = sorted(roads)
    if not names:
        return "no road"
    more = f" and {len(names) - limit} more" if len(names) > limit else ""
    return ", ".join(names[:limit]) + more
