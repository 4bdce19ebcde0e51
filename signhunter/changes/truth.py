"""The true change of every physical sign between two survey years of a synthetic world.

``synth --years`` writes ``OUT/truth/signs.parquet`` (the ``truth_signs`` table): one row per
sign per year, with ``year``, ``present`` (standing in that year's survey), ``post_id`` (stable
across the years of a road) and ``slot`` (its place on the post, from the top). A physical sign
is the key (road, post_id, slot); between years ``old`` and ``new`` its change is

* ``added``: present in ``new`` only; ``removed``: present in ``old`` only;
* ``replaced``: present in both with another label;
* ``moved``: present in both with the same label at another position (more than
  :data:`SAME_PLACE_M` apart);
* ``unchanged``: the same label at the same position.

A change is *observable* only where the surveys that have to show it saw the place: for a
pair (unchanged, moved, replaced) the sign is boxed in at least one frame (``annotated``) of
both years; a removed sign is boxed in ``old`` *and* the ``new`` survey's camera passed its
place; an added one is boxed in ``new`` and the ``old`` camera passed its place. "Passed" is
the annotation's geometry on that year's true poses (``truth/poses.parquet``; the world's
``synth.json``: :class:`ViewGeometry`): some frame had the place within the annotation's
distances, inside the field of view, with the sign's face turned to the camera. A removal
where the new survey never drove is no more to be found than a sign no frame shows; without
the poses (a world written before them) only the boxing is asked. Unobservable changes are no
part of the truth to score against.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.changes.coverage import camera_frame
from signhunter.changes.stage import road_of
from signhunter.errors import InputError
from signhunter.geo import haversine_m
from signhunter.tables import read_table

SAME_PLACE_M = 0.01  # synth moves a post by 1.5-6 m; anything less is the same place
KEY = ("road", "post_id", "slot")


@dataclass(frozen=True)
class ViewGeometry:
    """Where a synthetic camera boxes a sign (synth's annotation rules, docs/synth.md): its
    horizontal field of view, the distances, and how far the face may turn from the camera."""

    hfov_deg: float = 65.0
    min_distance_m: float = 5.0
    max_distance_m: float = 100.0
    max_facing_deg: float = 70.0

    @classmethod
    def of_world(cls, world: str | Path) -> ViewGeometry:
        """The geometry a world was annotated with (its ``synth.json``), else the defaults."""
        root = Path(world)
        root = root if root.is_dir() else root.parent.parent  # WORLD/truth/signs.parquet
        try:
            config = json.loads((root / "synth.json").read_text()).get("config", {})
        except (OSError, ValueError, AttributeError):
            return cls()
        known = {k: float(config[k]) for k in cls.__dataclass_fields__ if k in config}
        return cls(**known)


def read_truth_poses(world: str | Path) -> pd.DataFrame | None:
    """``WORLD/truth/poses.parquet`` (every frame's true camera pose, per year) with ``road``,
    or None where the world has none (given the signs file itself: the one beside it)."""
    path = Path(world)
    path = (path / "truth" if path.is_dir() else path.parent) / "poses.parquet"
    if not path.is_file():
        return None
    poses = read_table(path, "truth_poses")
    if "road" not in poses.columns:
        poses["road"] = [road_of(s) for s in poses["segment"]]
    poses["road"] = poses["road"].astype(str)
    return poses


def in_view(lat, lon, facing_deg, poses: pd.DataFrame, geometry: ViewGeometry) -> np.ndarray:
    """Per place (arrays; ``facing_deg`` the azimuth its face points to, NaN: any): whether a
    camera of ``poses`` (true positions and headings) had it within the geometry's distances,
    inside its field of view, the face turned to the camera by at most ``max_facing_deg``."""
    lat = np.asarray(lat, dtype=np.float64)
    facing = np.asarray(facing_deg, dtype=np.float64)
    if not len(lat) or poses.empty:
        return np.zeros(len(lat), dtype=bool)
    east, north, forward, side = camera_frame(
        lat, lon, poses["true_lat"], poses["true_lon"], poses["true_heading"]
    )
    dist = np.hypot(east, north)
    seen = (dist >= geometry.min_distance_m) & (dist <= geometry.max_distance_m) & (forward > 0)
    seen &= np.abs(side) <= forward * np.tan(np.radians(geometry.hfov_deg / 2.0))
    to_camera = np.degrees(np.arctan2(-east, -north))  # azimuth from the place to the camera
    turn = np.abs((to_camera - facing[:, None] + 180.0) % 360.0 - 180.0)
    seen &= ~(turn > geometry.max_facing_deg)  # NaN facing: not asked
    return seen.any(axis=1)


def _passed(m, mask, side, poses, year, geometry) -> np.ndarray:
    """For the rows ``mask`` of the merged truth: whether ``year``'s cameras passed the place
    of their ``side`` (``old``/``new``) sign, road by road."""
    out = np.zeros(len(m), dtype=bool)
    cams = poses[poses["year"].astype(int) == year]
    for road in sorted(set(m.loc[mask, "road"].astype(str))):
        rows = mask & (m["road"].astype(str) == road).to_numpy()
        facing = m.loc[rows, f"facing_deg_{side}"] if f"facing_deg_{side}" in m else np.nan
        out[rows] = in_view(
            m.loc[rows, f"lat_{side}"],
            m.loc[rows, f"lon_{side}"],
            np.broadcast_to(np.asarray(facing, dtype=np.float64), (int(rows.sum()),)),
            cams[cams["road"] == road],
            geometry,
        )
    return out


def read_truth_signs(world: str | Path) -> pd.DataFrame:
    """``WORLD/truth/signs.parquet`` (or that file itself), with ``road`` and ``slot`` filled
    in where an older world lacks them (the segment without its year; slot 0)."""
    path = Path(world)
    if path.is_dir():
        path = path / "truth" / "signs.parquet"
    if not path.is_file():
        raise InputError(
            "no truth/signs.parquet: give a world written by signhunter synth --years", world
        )
    truth = read_table(path, "truth_signs")
    if "road" not in truth.columns:
        truth["road"] = [road_of(s) for s in truth["segment"]]
    if "slot" not in truth.columns:
        truth["slot"] = 0
    truth["road"] = truth["road"].astype(str)
    return truth


def true_changes(
    truth: pd.DataFrame,
    old_year: int,
    new_year: int,
    poses: pd.DataFrame | None = None,
    geometry: ViewGeometry | None = None,
) -> pd.DataFrame:
    """One row per physical sign standing in either year: ``road, post_id, slot, change,
    observable``, ``old_id``/``new_id`` (its truth sign ids, None where absent),
    ``old_label``/``new_label`` and ``distance_m`` (between its two true positions).
    ``poses`` (:func:`read_truth_poses`): a removed or added sign is observable only where the
    other year's camera passed its place (module docstring)."""
    years = set(map(int, truth["year"]))
    for y in (old_year, new_year):
        if y not in years:
            raise InputError(
                f"the truth has no survey of {y} (it has {', '.join(map(str, sorted(years)))})"
            )
    cols = [*KEY, "sign_id", "label", "lat", "lon", "annotated"]
    cols += ["facing_deg"] if "facing_deg" in truth.columns else []
    standing = truth[truth["present"].astype(bool)]
    o = standing[standing["year"] == old_year][cols]
    n = standing[standing["year"] == new_year][cols]
    m = o.merge(n, on=list(KEY), how="outer", suffixes=("_old", "_new"), indicator=True)
    both = (m["_merge"] == "both").to_numpy()
    dist = np.full(len(m), np.nan)
    if both.any():
        dist[both] = haversine_m(
            m.loc[both, "lat_old"],
            m.loc[both, "lon_old"],
            m.loc[both, "lat_new"],
            m.loc[both, "lon_new"],
        )
    relabel = (m["label_old"].astype(str) != m["label_new"].astype(str)).to_numpy()
    change = np.where(
        m["_merge"] == "left_only",
        "removed",
        np.where(
            m["_merge"] == "right_only",
            "added",
            np.where(relabel, "replaced", np.where(dist > SAME_PLACE_M, "moved", "unchanged")),
        ),
    )
    ann_o = m["annotated_old"].astype("boolean").fillna(False).to_numpy(bool)
    ann_n = m["annotated_new"].astype("boolean").fillna(False).to_numpy(bool)
    observable = np.where(
        change == "removed", ann_o, np.where(change == "added", ann_n, ann_o & ann_n)
    )
    if poses is not None:
        geometry = geometry or ViewGeometry()
        gone, new = change == "removed", change == "added"
        observable &= ~gone | _passed(m, gone & observable, "old", poses, new_year, geometry)
        observable &= ~new | _passed(m, new & observable, "new", poses, old_year, geometry)
    out = pd.DataFrame(
        {
            "road": m["road"].astype(str),
            "post_id": m["post_id"].astype(np.int64),
            "slot": m["slot"].astype(np.int64),
            "change": change,
            "observable": observable,
            "old_id": m["sign_id_old"].astype(object).where(m["sign_id_old"].notna(), None),
            "new_id": m["sign_id_new"].astype(object).where(m["sign_id_new"].notna(), None),
            "old_label": m["label_old"].astype(object).where(m["label_old"].notna(), None),
            "new_label": m["label_new"].astype(object).where(m["label_new"].notna(), None),
            "distance_m": dist,
        }
    )
    return out.sort_values(list(KEY), kind="stable").reset_index(drop=True)


def year_truth(truth: pd.DataFrame, year: int) -> pd.DataFrame:
    """The signs a survey of ``year`` could be scored against (present and annotated), one row
    each, with ``segment`` set to the road (so they match predictions by road)."""
    t = truth[(truth["year"] == year) & truth["present"].astype(bool) & truth["annotated"]]
    return t.assign(segment=t["road"].astype(str)).reset_index(drop=True)
