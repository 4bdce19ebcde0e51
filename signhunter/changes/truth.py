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

A change is *observable* only where the survey that has to show it saw the sign: boxed in at
least one frame (``annotated``) of ``old`` for a removed sign, of ``new`` for an added one, of
both for the others. Unobservable changes are no part of the truth to score against (no
detector can find a sign no frame shows).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.changes.stage import road_of
from signhunter.errors import InputError
from signhunter.geo import haversine_m
from signhunter.tables import read_table

SAME_PLACE_M = 0.01  # synth moves a post by 1.5-6 m; anything less is the same place
KEY = ("road", "post_id", "slot")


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


def true_changes(truth: pd.DataFrame, old_year: int, new_year: int) -> pd.DataFrame:
    """One row per physical sign standing in either year: ``road, post_id, slot, change,
    observable``, ``old_id``/``new_id`` (its truth sign ids, None where absent),
    ``old_label``/``new_label`` and ``distance_m`` (between its two true positions)."""
    years = set(map(int, truth["year"]))
    for y in (old_year, new_year):
        if y not in years:
            raise InputError(
                f"the truth has no survey of {y} (it has {', '.join(map(str, sorted(years)))})"
            )
    cols = [*KEY, "sign_id", "label", "lat", "lon", "annotated"]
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
