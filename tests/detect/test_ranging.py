"""The size prior of the offsets: fitted from a pinhole world, applied, fused, saved, read."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from detect_world import FOCAL, SIGN_M, H, W, project

from signhunter.detect import ranging
from signhunter.detect.ranging import RangeConfig, RangeModel
from signhunter.errors import ConfigError, ModelError


def test_fit_recovers_k_and_focal_of_the_pinhole_world(world):
    _, survey = world
    model = ranging.fit_range_model(survey.annotations, RangeConfig(min_count=1))
    # every sign of the tiny world is SIGN_M tall: K = f * H for each class, up to the XML's
    # whole-pixel boxes (signs 5 to 14 px tall: a rounding of 1/2 px is up to 10 %)
    for label in survey.annotations["label"].unique():
        assert model.k[label] == pytest.approx(FOCAL * SIGN_M, rel=0.05)
    assert model.k_default == pytest.approx(FOCAL * SIGN_M, rel=0.03)
    assert model.focal_px == pytest.approx(FOCAL, rel=0.03)
    assert model.spread_default < 0.1
    assert sum(model.counts.values()) > 0


def test_size_offsets_invert_the_projection():
    model = RangeModel({"A": FOCAL * SIGN_M}, FOCAL * SIGN_M * 2, FOCAL)
    boxes = np.array([project(20.0, -4.0), project(12.5, 3.0)])
    fwd, left = model.size_offsets(boxes, ["A", "A"], W)
    np.testing.assert_allclose(fwd, [20.0, 12.5], rtol=1e-9)
    np.testing.assert_allclose(left, [-4.0, 3.0], rtol=1e-9)
    # an unknown class takes the default K: twice the size, twice the range
    fwd, _ = model.size_offsets(boxes[:1], ["other"], W)
    np.testing.assert_allclose(fwd, [40.0], rtol=1e-9)


def test_height_bias_is_divided_out_of_the_box():
    cfg = RangeConfig(height_bias=np.log(1.2))  # the detector's boxes are 20 % too tall
    model = RangeModel({}, 100.0, FOCAL, config=cfg)
    fwd, _ = model.size_offsets(np.array([[0.0, 0.0, 10.0, 12.0]]), ["A"], W)
    assert fwd[0] == pytest.approx(100.0 / (12.0 / 1.2))


def test_fusion_is_inverse_variance_in_log_range_with_the_column_bearing():
    # spread 0: the size prior's relative error is the box height's
    box = np.array([project(20.0, -4.0)])
    cfg = RangeConfig(rel_sigma_network=0.1, rel_sigma_height=0.1)  # equal weights
    model = RangeModel({"A": FOCAL * SIGN_M}, FOCAL * SIGN_M, FOCAL, config=cfg)
    fwd, left = ranging.fuse_offsets(model, box, ["A"], W, H, np.array([45.0]))
    # equal weights: the geometric mean of 20 (size) and 45 (network) is 30
    assert fwd[0] == pytest.approx(30.0)
    # the bearing is the box column's (left / forward = -4 / 20), not the network's (0)
    assert left[0] == pytest.approx(-4.0 / 20.0 * 30.0)
    # a network 3x as sure (sigma 1/3) weighs 9x: log Z = (log 20 + 9 log 45) / 10
    sure = replace(model, config=replace(cfg, rel_sigma_network=0.1 / 3))
    fwd, _ = ranging.fuse_offsets(sure, box, ["A"], W, H, np.array([45.0]))
    assert fwd[0] == pytest.approx(np.exp((np.log(20.0) + 9 * np.log(45.0)) / 10))


def test_a_box_cut_by_the_top_edge_keeps_the_network_range():
    model = RangeModel({"A": FOCAL * SIGN_M}, FOCAL * SIGN_M, FOCAL)
    box = np.array([[90.0, 0.0, 100.0, 10.0]])  # y1 = 0: its height is cut
    fwd, left = ranging.fuse_offsets(model, box, ["A"], W, H, np.array([17.0]))
    assert fwd[0] == pytest.approx(17.0)
    assert left[0] == pytest.approx((W / 2 - 95.0) / FOCAL * 17.0)


def test_resolve_source_names_the_choices_and_needs_a_model_for_size():
    model = RangeModel({}, 100.0, FOCAL)
    assert ranging.resolve_source("auto", model) == "fused"
    assert ranging.resolve_source("auto", None) == "network"
    assert ranging.resolve_source("network", model) == "network"
    with pytest.raises(ConfigError, match="expected one of auto, fused, network, size"):
        ranging.resolve_source("pinhole", model)
    with pytest.raises(ConfigError, match="range.json"):
        ranging.resolve_source("size", None)


def test_save_and_read_round_trip(tmp_path):
    cfg = RangeConfig(min_count=3, rel_sigma_network=0.2, rel_sigma_height=0.07, height_bias=-0.1)
    model = RangeModel({"A": 900.0, "B": 1200.5}, 1000.0, 1500.0, {"A": 0.05}, 0.1, {"A": 9}, cfg)
    path = ranging.save_range_model(model, tmp_path, {"command": "x"})
    assert path == tmp_path / ranging.RANGE_FILE
    assert ranging.read_range_model(tmp_path) == model


_HEADER = {"format": "signhunter-model", "format_version": 2, "kind": "range"}


@pytest.mark.parametrize(
    "text, message",
    [
        ("{not json", "not valid JSON"),
        (json.dumps({"format": "other"}), "not a signhunter range model"),
        (json.dumps({"format": "signhunter-model", "format_version": 99}), "format version 99"),
        (json.dumps(_HEADER | {"kind": "detector"}), "holds a 'detector' model"),
        (json.dumps(_HEADER | {"model": {}}), "malformed"),
        (json.dumps(_HEADER), "has no 'model' object"),
        # the first format is still read (and checked)
        (json.dumps({"format": "signhunter-range-model", "format_version": 1}), "no 'model'"),
    ],
)
def test_a_bad_range_file_is_one_line_naming_it(tmp_path, text, message):
    (tmp_path / ranging.RANGE_FILE).write_text(text)
    with pytest.raises(ModelError, match=message) as err:
        ranging.read_range_model(tmp_path)
    assert ranging.RANGE_FILE in str(err.value)


def test_a_non_positive_k_is_refused():
    with pytest.raises(ConfigError, match="finite and > 0"):
        RangeModel({"A": -1.0}, 100.0, FOCAL)
    with pytest.raises(ConfigError, match="finite and > 0"):
        RangeModel({}, 100.0, float("nan"))


def test_too_few_annotations_is_a_named_error(world):
    _, survey = world
    with pytest.raises(ConfigError, match="usable annotations"):
        ranging.fit_range_model(survey.annotations.iloc[:1])


def test_measure_noise_of_known_errors(world):
    _, survey = world
    ann = survey.annotations.reset_index(drop=True)
    fwd, _ = ranging._offsets_of(ann, "spherical")
    n = len(ann)
    # detections on the truth boxes, 10 % taller; network ranges off by exactly +-10 %
    signs = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    dets = ann[["segment", "image", "x1", "y1", "x2", "y2"]].copy()
    dets["y2"] = dets["y1"] + 1.1 * (dets["y2"] - dets["y1"])
    dets["score"] = 0.9
    dets["forward_m"] = fwd * np.exp(0.1 * signs)
    noise = ranging.measure_range_noise(dets, ann)
    assert noise.n == n
    assert noise.rel_sigma_network == pytest.approx(1.4826 * 0.1, rel=1e-6)
    assert noise.height_bias == pytest.approx(np.log(1.1), rel=1e-4)
    assert noise.rel_sigma_height == pytest.approx(1e-3)  # the floor: no spread about the bias


def test_measure_noise_without_overlaps_is_a_named_error(world):
    _, survey = world
    dets = pd.DataFrame(
        {"segment": ["nowhere"], "image": ["x.jpg"], "x1": [0.0], "y1": [0.0], "x2": [1.0]}
        | {"y2": [1.0], "score": [1.0], "forward_m": [5.0]}
    )
    with pytest.raises(ConfigError, match="expected >= 10"):
        ranging.measure_range_noise(dets, survey.annotations)
