"""The sign-confidence model: its features, the logistic fit, the JSON file, the filter."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from signhunter.condense.confidence import (
    FEATURES,
    NEAREST_CAP_M,
    ConfidenceModel,
    best_threshold,
    default_confidence_path,
    fit_confidence,
    load_confidence,
    save_confidence,
    sign_features,
)
from signhunter.condense.confidence_fit import labelled_signs, train_confidence
from signhunter.condense.config import CondenseConfig
from signhunter.condense.stage import condense, condense_all
from signhunter.errors import ConfigError, ModelError
from signhunter.geo import local_en_inverse


def _three_tracks(make_track) -> pd.DataFrame:
    """Track 1: 3 frames (0-2) of a sign 40 m north; track 2: one frame (5) of a sign 3 m
    beside track 1's; track 3: one frame (9, the last) of a sign far away."""
    a = make_track([(0, 0), (0, 10), (0, 20)], (5.0, 40.0), track_id=1, scores=[0.5, 0.7, 0.9])
    b = make_track([(0, 0)], (8.0, 40.0), track_id=2, scores=[0.4], first_detection_id=3)
    c = make_track([(0, 200)], (5.0, 400.0), track_id=3, scores=[0.6], first_detection_id=4)
    b["frame"], c["frame"] = 5, 9
    a.loc[2, ["y1", "y2"]] = [100.0, 164.0]  # the tallest box of track 1: 64 px
    return pd.concat([a, b, c], ignore_index=True)


def test_features_are_what_the_track_says(make_track):
    config = CondenseConfig(stitch_radius_m=0.0, sign_filter="none")
    stitched, signs = condense_all(_three_tracks(make_track), config)
    f = sign_features(stitched, signs).set_index(signs["sign_id"])
    assert list(f.columns) == list(FEATURES)
    assert f.loc[1, "log_detections"] == pytest.approx(math.log(3))
    assert f.loc[1, "mean_score"] == pytest.approx((0.5 + 0.7 + 0.9) / 3)
    assert f.loc[1, "max_score"] == pytest.approx(0.9)
    assert f.loc[1, "log_max_height_px"] == pytest.approx(math.log(64))
    assert f.loc[2, "log_max_height_px"] == pytest.approx(math.log(20))
    # track 1's closest camera is 20 m south of its sign and 5 m west: range hypot(5, 20)
    assert f.loc[1, "log_min_range_m"] == pytest.approx(math.log(math.hypot(5, 20)), rel=1e-3)
    # signs 1 and 2 are 3 m apart; sign 3 is alone: the cap
    assert math.exp(f.loc[1, "log_nearest_m"]) == pytest.approx(3.0, abs=0.05)
    assert f.loc[2, "log_nearest_m"] == f.loc[1, "log_nearest_m"]
    assert f.loc[3, "log_nearest_m"] == pytest.approx(math.log(NEAREST_CAP_M))
    # the table's frames run 0..9: track 1 starts at 0, track 3 ends at 9, track 2 does neither
    assert f["at_segment_end"].to_dict() == {1: 1.0, 2: 0.0, 3: 1.0}
    # no crop classifier columns: those two cues are not read (NaN: the model's mean)
    assert f[["mean_class_score", "mean_sign_score"]].isna().all().all()
    # track 1's boxes are 20 x 20, 20 x 20, 20 x 64: median aspect 1, a STOP sign's (R1-1)
    assert f["aspect_mismatch"].tolist() == pytest.approx([0.0, 0.0, 0.0])
    # signs 5 m (tracks 1 and 3) and 8 m (track 2) right of the cameras
    assert np.exp(f["log_lateral_m"]).tolist() == pytest.approx([5.0, 8.0, 5.0], abs=0.02)
    # all three are STOP signs: track 2 (1 detection) lies 3 m from track 1 (3 detections);
    # track 3 (1 detection) has only track 1 stronger, 360 m away: the cap; track 1 has none
    assert math.exp(f.loc[2, "log_stronger_alike_m"]) == pytest.approx(3.0, abs=0.05)
    assert f.loc[1, "log_stronger_alike_m"] == pytest.approx(math.log(NEAREST_CAP_M))
    assert f.loc[3, "log_stronger_alike_m"] == pytest.approx(math.log(NEAREST_CAP_M))
    assert np.isfinite(f.drop(columns=["mean_class_score", "mean_sign_score"]).to_numpy()).all()


def test_no_signs_no_features():
    f = sign_features(pd.DataFrame(), pd.DataFrame())
    assert f.empty and list(f.columns) == list(FEATURES)


def _model(**kw) -> ConfidenceModel:
    n = len(FEATURES)
    base = dict(
        features=tuple(FEATURES),
        mean=(0.0,) * n,
        scale=(1.0,) * n,
        weights=(0.0,) * n,
        bias=0.0,
        threshold=0.5,
    )
    return ConfidenceModel(**{**base, **kw})


def test_prediction_is_the_logistic_of_the_standardised_sum():
    model = ConfidenceModel(
        features=("mean_score", "log_detections"),
        mean=(0.5, 0.0),
        scale=(0.25, 2.0),
        weights=(2.0, -1.0),
        bias=0.5,
    )
    x = pd.DataFrame({"log_detections": [4.0], "mean_score": [1.0], "other": [7.0]})
    z = 0.5 + 2.0 * (1.0 - 0.5) / 0.25 - 1.0 * (4.0 - 0.0) / 2.0
    assert model.predict(x)[0] == pytest.approx(1 / (1 + math.exp(-z)))
    with pytest.raises(ValueError, match="lacks mean_score"):
        model.predict(x.drop(columns="mean_score"))


def test_a_cue_not_read_counts_as_its_mean():
    model = ConfidenceModel(
        features=("mean_score", "mean_sign_score"),
        mean=(0.5, 0.9),
        scale=(0.25, 0.1),
        weights=(2.0, 3.0),
        bias=-1.0,
    )
    x = pd.DataFrame({"mean_score": [1.0, 1.0], "mean_sign_score": [np.nan, 0.9]})
    z = -1.0 + 2.0 * (1.0 - 0.5) / 0.25  # the sign score at its mean adds 0 either way
    assert model.predict(x) == pytest.approx([1 / (1 + math.exp(-z))] * 2)


def test_fit_leaves_unread_cues_out_of_mean_and_scale():
    rng = np.random.default_rng(1)
    n = 60
    truth = np.arange(n) % 2 == 0
    x = pd.DataFrame({"mean_score": np.where(truth, 0.8, 0.2) + 0.05 * rng.normal(size=n)})
    x["mean_sign_score"] = np.where(np.arange(n) < 40, 0.5 + np.arange(n) % 3, np.nan)
    model = fit_confidence(x, truth, int(truth.sum()), names=("mean_score", "mean_sign_score"))
    read = x["mean_sign_score"].dropna()
    assert model.mean[1] == pytest.approx(read.mean())
    assert model.scale[1] == pytest.approx(read.std(ddof=0))
    assert np.isfinite(model.predict(x)).all()
    with pytest.raises(ValueError, match="infinite"):
        fit_confidence(x.assign(mean_score=np.inf), truth, int(truth.sum()), names=("mean_score",))


def test_a_model_of_the_first_seven_cues_still_filters(make_track):
    # the model shipped before the twelve cues, kept as it was written
    from pathlib import Path

    first = load_confidence(Path(__file__).parent / "data" / "confidence-seven-cues.json")
    assert first.features == tuple(FEATURES)[:7] and first.threshold == 0.35
    result = condense(
        _three_tracks(make_track), CondenseConfig(stitch_radius_m=0.0), confidence=first
    )
    features = sign_features(
        *condense_all(
            _three_tracks(make_track), CondenseConfig(stitch_radius_m=0.0, sign_filter="none")
        )
    )
    want = first.predict(features) >= 0.35
    assert len(result.table) == int(want.sum()) and result.summary.dropped == int((~want).sum())


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"features": ("colour",)}, "unknown feature 'colour': expected one of"),
        ({"weights": (1.0,)}, f"weights has 1 values, expected {len(FEATURES)}"),
        ({"scale": (0.0,) * len(FEATURES)}, "scale must be > 0"),
        ({"mean": (math.nan,) * len(FEATURES)}, "mean holds a value that is not finite"),
        ({"threshold": 1.5}, "threshold must be in"),
        ({"bias": math.inf}, "bias must be finite"),
    ],
)
def test_a_bad_model_is_named(kw, message):
    with pytest.raises(ConfigError, match=message):
        _model(**kw)


finite = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(
    weights=st.lists(finite, min_size=len(FEATURES), max_size=len(FEATURES)),
    scale=st.lists(st.floats(0.01, 50), min_size=len(FEATURES), max_size=len(FEATURES)),
    bias=finite,
    threshold=st.floats(0, 1),
)
def test_json_round_trip(tmp_path_factory, weights, scale, bias, threshold):
    model = _model(weights=tuple(weights), scale=tuple(scale), bias=bias, threshold=threshold)
    path = tmp_path_factory.mktemp("m") / "c.json"
    save_confidence(replace(model, provenance={"command": "x"}), path)
    back = load_confidence(path)
    assert back == model and back.provenance == {"command": "x"}


def test_bad_model_files_are_one_line_errors(tmp_path):
    with pytest.raises(ModelError, match="no such sign-confidence model file"):
        load_confidence(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ModelError, match="not valid JSON") as err:
        load_confidence(bad)
    assert str(bad) in str(err.value) and "\n" not in str(err.value)
    doc = _model().to_dict()
    (tmp_path / "other.json").write_text(json.dumps({**doc, "format": "something"}))
    with pytest.raises(ModelError, match="not a signhunter confidence model"):
        load_confidence(tmp_path / "other.json")
    (tmp_path / "v9.json").write_text(json.dumps({**doc, "format_version": 9}))
    with pytest.raises(ModelError, match="format version 9"):
        load_confidence(tmp_path / "v9.json")
    del doc["model"]["bias"]
    (tmp_path / "nobias.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="lacks 'bias'"):
        load_confidence(tmp_path / "nobias.json")


def test_best_threshold_trades_precision_for_recall():
    # four signs, three true, and five truth signs; keeping the top three (0.9, 0.8, 0.6:
    # two true) gives F1 2*2 / (2*2 + 1 + 3); keeping all four gives 2*3 / (2*3 + 1 + 2)
    p = np.array([0.9, 0.8, 0.6, 0.2])
    t = np.array([True, False, True, True])
    threshold, f1 = best_threshold(p, t, n_truth=5)
    assert f1 == pytest.approx(2 * 3 / (2 * 3 + 1 + 2)) and threshold == 0.0
    # with a false sign at the bottom instead, dropping it wins
    threshold, f1 = best_threshold(p, np.array([True, True, True, False]), n_truth=3)
    assert f1 == pytest.approx(1.0) and 0.2 < threshold <= 0.6


def test_fit_separates_and_is_deterministic():
    rng = np.random.default_rng(0)
    n = 200
    truth = rng.random(n) < 0.6
    x = pd.DataFrame({name: rng.normal(size=n) for name in FEATURES})
    x["mean_score"] = np.where(truth, 0.7, 0.3) + 0.1 * rng.normal(size=n)
    a = fit_confidence(x, truth, n_truth=int(truth.sum()))
    b = fit_confidence(x, truth, n_truth=int(truth.sum()))
    assert a == b
    p = a.predict(x)
    assert p[truth].mean() > 0.8 > 0.2 > p[~truth].mean()  # nearly separable on one feature
    weights = dict(zip(a.features, a.weights, strict=True))
    assert weights["mean_score"] == max(weights.values()) > 1.0
    assert ((p >= a.threshold) == truth).mean() > 0.95
    with pytest.raises(ValueError, match="at least two true and two false"):
        fit_confidence(x.iloc[:3], np.array([True, True, True]), n_truth=3)


def test_shipped_model_loads_and_uses_every_feature():
    model = load_confidence()
    assert model.features == tuple(FEATURES)
    assert 0.0 < model.threshold < 1.0
    assert "signhunter train confidence" in model.provenance["command"]
    assert default_confidence_path().name == "confidence.json"


def test_filter_modes(make_track):
    tracks = _three_tracks(make_track)
    base = CondenseConfig(stitch_radius_m=0.0, sign_filter="confidence")
    everything = condense(tracks, replace(base, sign_filter="none")).table
    assert sorted(everything["sign_id"]) == [1, 2, 3]
    assert everything["confidence"].between(0, 1).all()
    keep_all = condense(tracks, replace(base, min_confidence=0.0)).table
    assert len(keep_all) == 3
    assert condense(tracks, replace(base, min_confidence=1.0)).table.empty
    # an explicit model: the filter keeps what its threshold says
    model = _model(features=("mean_score",), mean=(0.5,), scale=(0.1,), weights=(5.0,))
    result = condense(tracks, base, confidence=model)
    kept = result.table
    assert sorted(kept["sign_id"]) == [1, 3]  # mean scores 0.7 and 0.6 over 0.5; 0.4 is not
    s = result.summary
    assert (s.tracks, s.signs, s.dropped, s.kept) == (3, 3, 1, 3 - 1)
    assert s.detections == len(tracks) and s.sign_filter == "confidence"
    with pytest.raises(ConfigError, match="unknown sign filter 'best': expected one of"):
        CondenseConfig(sign_filter="best")


def test_labelled_signs_and_training(make_track):
    tracks = _three_tracks(make_track)
    lat, lon = local_en_inverse(44.1679, -73.2520, 5.0, 40.0)
    annotations = pd.DataFrame(
        {
            "segment": ["seg"],
            "image": ["JPEGImages/000000.jpg"],
            "frame": [0],
            "camera_lat": [44.1679],
            "camera_lon": [-73.2520],
            "camera_heading": [0.0],
            "width": [1920],
            "height": [1080],
            "sign_id": ["A"],
            "label": ["R1-1"],
            "x1": [100.0],
            "y1": [100.0],
            "x2": [120.0],
            "y2": [120.0],
            "lat": [float(lat)],
            "lon": [float(lon)],
            "side": ["right"],
            "assembly": [False],
        }
    )
    config = CondenseConfig(stitch_radius_m=0.0)
    got = labelled_signs(tracks, annotations, config, radius_m=15.0)
    # sign 1 sits on A; sign 2 is 3 m beside it but A is taken; sign 3 is 360 m away
    assert got.is_true.tolist() == [True, False, False] and got.n_truth == 1
    assert list(got.features.columns) == list(FEATURES)
    model = train_confidence([got, got], provenance={"command": "test"})
    assert model.provenance == {"command": "test"}
    assert asdict(model)["features"] == tuple(FEATURES)
    with pytest.raises(ValueError, match="no labelled signs"):
        train_confidence([])


def test_an_infinite_cue_is_an_error_not_a_dropped_sign():
    model = _model(features=("mean_score",), mean=(0.5,), scale=(0.1,), weights=(0.0,))
    with pytest.raises(ValueError, match="cue mean_score is infinite"):
        model.predict(pd.DataFrame({"mean_score": [0.5, math.inf]}))
