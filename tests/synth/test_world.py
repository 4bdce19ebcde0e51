"""The hard cases of the issue, each present in a modest world (geometry only, no pixels)."""

from __future__ import annotations

import numpy as np
import pytest

from signhunter.errors import ConfigError
from signhunter.geo import angle_diff_deg, haversine_m
from signhunter.synth.config import SynthConfig
from signhunter.synth.generate import world_tables
from signhunter.synth.surveys import build_road_world, environments_for


@pytest.fixture(scope="module")
def world():
    return world_tables(SynthConfig(segments=3, frames=70, seed=11))


def test_three_environments_in_a_mixed_world():
    assert sorted(environments_for(SynthConfig(segments=3, seed=4))) == ["highway", "rural", "town"]


def test_spacing_runs_from_standing_still_to_about_25_m(world):
    gaps = world["poses"]["spacing_m"].dropna()
    assert gaps.min() < 0.5  # stopped at a stop sign
    assert 20.0 < gaps.max() <= 25.0 + 1e-6
    assert 5.0 < gaps.mean() < 16.0


def test_town_drive_turns_ninety_degrees(world):
    """An intersection turn: the signed heading changes by 90 +- 5 degrees within ten frames
    and is steady (+- 3 degrees) for the five frames after it."""
    p = world["poses"]
    town = p[p["environment"] == "town"]["true_heading"].to_numpy()
    cum = np.concatenate([[0.0], np.cumsum(angle_diff_deg(town[1:], town[:-1]))])
    turns = [
        (i, j)
        for i in range(len(cum))
        for j in range(i + 1, min(i + 11, len(cum) - 5))
        if abs(abs(cum[j] - cum[i]) - 90.0) <= 5.0 and np.ptp(cum[j : j + 6]) <= 3.0
    ]
    assert turns


def test_recorded_gps_and_heading_have_metre_and_degree_errors(world):
    p = world["poses"]
    err = haversine_m(p["true_lat"], p["true_lon"], p["camera_lat"], p["camera_lon"])
    assert 0.5 < np.mean(err) < 6.0
    herr = np.abs(angle_diff_deg(p["camera_heading"], p["true_heading"]))
    assert 0.3 < herr.mean() < 5.0


def test_signs_on_both_sides_within_5_to_100_m(world):
    a = world["annotations"]
    assert set(a["side"]) == {"left", "right"}
    assert a["distance_m"].min() < 20.0 and a["distance_m"].max() > 70.0
    assert a["distance_m"].between(5.0, 100.0).all()


def test_assemblies_of_near_identical_signs_share_a_position(world):
    a = world["annotations"]
    asm = a[a["assembly"]]
    assert len(asm) > 0
    per_pos = asm.groupby(["segment", "frame", "lat", "lon"])["sign_id"].nunique()
    assert per_pos.max() >= 2
    assert asm["sign_id"].str.match(r"^\d_").all()
    s = world["signs"]
    same = (
        s[s["assembly"]]
        .groupby(["segment", "post_id"])["label"]
        .agg(lambda x: x.duplicated().any())
    )
    assert same.any()  # the same class twice on one post


def test_signs_seen_in_only_one_frame_and_ids_stable_across_frames(world):
    a = world["annotations"]
    per_sign = a.groupby(["segment", "sign_id"])["frame"].nunique()
    assert (per_sign == 1).any() and (per_sign >= 3).any()
    # one physical sign keeps one id and one position
    assert (a.groupby(["segment", "sign_id"])[["lat", "lon"]].nunique() == 1).all().all()


def test_facing_away_occluded_and_small_signs_are_not_annotated(world):
    v = world["views"]
    reasons = set(v["reason"])
    assert {"facing_away", "occluded", "too_far", "too_small", "annotated"} <= reasons
    assert not v[v["reason"] == "facing_away"]["annotated"].any()
    s = world["signs"]
    away = s[s["serves"] == "opposite"]
    assert len(away) and not away["annotated"].any()


def test_look_alikes_and_occluders_stand_beside_the_roads():
    cfg = SynthConfig(segments=3, frames=40, seed=2)
    kinds = set()
    trees = 0
    for i, env in enumerate(environments_for(cfg)):
        w = build_road_world(cfg, i, env)
        kinds |= {p.kind for p in w.scenery.panels}
        trees += len(w.scenery.trees)
    assert {"billboard", "business_sign"} <= kinds
    assert trees > 10


@pytest.mark.slow
def test_later_years_change_the_inventory_and_keep_unchanged_ids():
    cfg = SynthConfig(
        segments=2,
        frames=30,
        seed=8,
        years=3,
        environment="town",
        p_removed=0.15,
        p_moved=0.15,
        p_replaced=0.15,
        p_added=0.15,
    )
    s = world_tables(cfg)["signs"]
    assert set(s[s["year"] == 2012]["change"]) == {"initial"}
    later = s[s["year"] > 2012]
    assert {"unchanged", "added", "removed", "moved", "replaced"} <= set(later["change"])
    y0 = s[(s["year"] == 2012)].set_index(["road", "post_id", "slot"])["sign_id"]
    y1 = s[(s["year"] == 2013) & (s["change"] == "unchanged")].set_index(
        ["road", "post_id", "slot"]
    )
    assert (y1["sign_id"] == y0.reindex(y1.index)).all()
    moved = s[(s["year"] == 2013) & (s["change"] == "moved")]
    assert (moved["sign_id"] != moved["previous_sign_id"]).all()
    assert s["segment"].str.match(r"^\d{4}/seg_\d{3}$").all()


@pytest.mark.slow
def test_default_world_frames_are_about_8_m_apart():
    # the paper (Datasets): "a spacing of around 8 meters", at about one frame a second
    gaps = world_tables(SynthConfig(render=False))["poses"]["spacing_m"].dropna()
    assert len(gaps) == 3 * (60 - 1)
    assert 6.0 <= gaps.mean() <= 10.0
    assert 18.0 <= gaps.max() <= 30.0
    assert gaps.min() < 0.5


def test_mixed_world_follows_its_environment_weights():
    envs = environments_for(SynthConfig(segments=200, seed=5))
    counts = {e: envs.count(e) for e in ("town", "rural", "highway")}
    # 3 sure (one each) + 197 drawn 0.4 / 0.4 / 0.2: highway about half as often as town
    assert counts["highway"] < counts["town"] and counts["highway"] < counts["rural"]
    assert 3 + 197 * 0.2 - 25 < counts["highway"] < 3 + 197 * 0.2 + 25
    only = environments_for(SynthConfig(segments=5, seed=5, mix=(0.0, 1.0, 0.0)))
    assert only == ["rural"] * 5
    with pytest.raises(ConfigError, match="mix"):
        SynthConfig(mix=(0.0, 0.0, 0.0))
