from __future__ import annotations

import json
import math

import numpy as np
import pytest

from signhunter.errors import ConfigError, SchemaError
from signhunter.evaluate.config import EvaluateConfig
from signhunter.evaluate.matching import match_signs
from signhunter.evaluate.metrics import metrics_json
from signhunter.evaluate.stage import evaluate
from signhunter.evaluate.truth import truth_signs
from signhunter.geo import haversine_m
from signhunter.tables import MATCHES, empty_frame, to_arrow


def test_truth_signs_collapse_annotations(annotations):
    ann = annotations(
        [
            ("D3-1_a", "s", "D3-1", 0.0, 10.0),
            ("0_D1-1_b", "s", "D1-1", 5.0, 20.0),
            ("1_D1-1_b", "s", "D1-1", 5.0, 20.0),
        ],
        frames_per_sign=3,
    )
    truth = truth_signs(ann)
    assert list(truth.sign_id) == ["D3-1_a", "0_D1-1_b", "1_D1-1_b"]  # assembly: two signs
    assert list(truth.n_annotations) == [3, 3, 3]
    assert list(truth.first_frame) == [0, 1, 2] and list(truth.last_frame) == [2, 3, 4]
    assert (truth.lat.to_numpy() == ann.lat.to_numpy()[::3]).all()  # not averaged, not rounded
    assert (truth.spread_m == 0).all()


def test_counts_and_ratios(signs, annotations):
    # truth: 3 signs; predictions: 2 within 15 m of distinct truth signs, 1 far away
    truth = annotations(
        [("a", "s", "R1-1", 0, 0), ("b", "s", "R1-1", 0, 100), ("c", "s", "W1-1", 0, 200)]
    )
    pred = signs([(1, "s", "R1-1", 3, 4), (2, "s", "R2-1", 0, 106), (3, "s", "R1-1", 0, 400)])
    result = evaluate(pred, truth, EvaluateConfig(radius_m=15))
    m, matches = result.summary, result.table
    assert (m["tp"], m["fp"], m["fn"]) == (2, 1, 1)
    assert m["precision"] == pytest.approx(2 / (2 + 1))
    assert m["recall"] == pytest.approx(2 / (2 + 1))
    assert m["f1"] == pytest.approx(2 * 2 / (2 * 2 + 1 + 1))
    assert m["error_mean_m"] == pytest.approx((5 + 6) / 2, abs=1e-3)
    assert m["error_median_m"] == pytest.approx((5 + 6) / 2, abs=1e-3)
    assert m["error_std_m"] == pytest.approx(0.5, abs=1e-3)
    assert m["error_p90_m"] == pytest.approx(5 + 0.9 * (6 - 5), abs=1e-3)
    assert m["label_accuracy"] == pytest.approx(1 / 2)  # class-agnostic: R2-1 matched R1-1
    # per class: TP/FN under the truth label, FP under the predicted one
    assert (m["per_class"]["R1-1"]["tp"], m["per_class"]["R1-1"]["fp"]) == (2, 1)
    assert (m["per_class"]["W1-1"]["fn"], m["per_class"]["W1-1"]["recall"]) == (1, 0.0)
    assert m["per_segment"]["s"]["tp"] == 2
    to_arrow(matches, MATCHES)
    assert list(matches.outcome) == ["TP", "TP", "FP", "FN"]
    tp = matches[matches.outcome == "TP"]
    assert (
        tp.distance_m.to_numpy()
        == haversine_m(tp.pred_lat, tp.pred_lon, tp.truth_lat, tp.truth_lon)
    ).all()


def test_optimal_matching_beats_greedy(signs, annotations):
    # truth A at 0 m and B at 14 m up the road; prediction 1 at 3 m (3 m from A, 11 m from B),
    # prediction 2 at -10 m (10 m from A, 24 m from B). Greedy nearest-first takes 1-A (3 m,
    # the closest pair of all) and leaves 2 with nothing within 15 m; the optimal one-to-one
    # matching pairs 1-B and 2-A.
    truth = annotations([("A", "s", "X", 0, 0), ("B", "s", "X", 0, 14)])
    pred = signs([(1, "s", "X", 0, 3), (2, "s", "X", 0, -10)])
    result = evaluate(pred, truth, EvaluateConfig(radius_m=15))
    m, matches = result.summary, result.table
    assert m["tp"] == 2 and m["fp"] == 0 and m["fn"] == 0
    tp = matches[matches.outcome == "TP"]
    assert dict(zip(tp.pred_sign_id.astype(int), tp.truth_sign_id, strict=True)) == {1: "B", 2: "A"}
    assert m["error_mean_m"] == pytest.approx((11 + 10) / 2, abs=1e-6)
    # what greedy nearest-first would have done on the same distances:
    d = {(1, "A"): 3.0, (1, "B"): 11.0, (2, "A"): 10.0, (2, "B"): 24.0}
    used_p, used_t, greedy = set(), set(), 0
    for (p, t), dist in sorted(d.items(), key=lambda kv: kv[1]):
        if dist <= 15 and p not in used_p and t not in used_t:
            used_p.add(p)
            used_t.add(t)
            greedy += 1
    assert greedy == 1 < m["tp"]


def test_match_class_requires_the_same_label(signs, annotations):
    truth = annotations([("a", "s", "R1-1", 0, 0)])
    pred = signs([(1, "s", "W1-1", 0, 2), (2, "s", "R1-1", 0, 10)])
    agnostic = evaluate(pred, truth, EvaluateConfig(radius_m=15)).summary
    result = evaluate(pred, truth, EvaluateConfig(radius_m=15, match_class=True))
    strict, matches = result.summary, result.table
    assert agnostic["error_mean_m"] == pytest.approx(2, abs=1e-3)  # nearest, wrong class
    assert (strict["tp"], strict["fp"], strict["fn"]) == (1, 1, 0)
    assert strict["error_mean_m"] == pytest.approx(10, abs=1e-3)
    assert matches.loc[matches.outcome == "TP", "pred_sign_id"].tolist() == [2]
    assert strict["label_accuracy"] == 1.0 and strict["match_class"] is True


def test_radius_is_inclusive_and_exclusive_beyond(signs, annotations):
    truth = annotations([("a", "s", "X", 0, 0)])
    pred = signs([(1, "s", "X", 0, 15.001)])
    assert evaluate(pred, truth, EvaluateConfig(radius_m=15)).summary["tp"] == 0
    assert evaluate(pred, truth, EvaluateConfig(radius_m=15.01)).summary["tp"] == 1


def test_segments_are_matched_apart(signs, annotations):
    # the same place in two segments: a prediction of segment b never matches truth of a
    truth = annotations([("a", "a", "X", 0, 0), ("b", "b", "X", 0, 0)])
    pred = signs([(1, "b", "X", 0, 1), (2, "b", "X", 0, 2)])
    m = evaluate(pred, truth).summary
    assert (m["tp"], m["fp"], m["fn"]) == (1, 1, 1)
    assert m["per_segment"]["a"]["fn"] == 1 and m["per_segment"]["a"]["precision"] is None
    assert m["per_segment"]["b"]["precision"] == pytest.approx(1 / 2)


def test_segment_missing_in_truth_is_fp_and_named(signs, annotations):
    truth = annotations([("a", "a", "X", 0, 0)])
    pred = signs([(1, "a", "X", 0, 1), (2, "zz", "X", 0, 0)])
    m = evaluate(pred, truth).summary
    assert (m["tp"], m["fp"], m["fn"]) == (1, 1, 0)
    assert m["segments_missing_truth"] == ["zz"]
    # a segment that the survey covers but that holds no sign is not "missing"
    m = evaluate(pred, truth, truth_segments=["a", "zz", "empty"]).summary
    assert m["segments_missing_truth"] == []
    assert m["per_segment"]["empty"]["tp"] == 0 and m["n_segments"] == 3


def test_empty_truth_is_a_clear_zero(signs):
    pred = signs([(1, "s", "X", 0, 0), (2, "s", "X", 0, 50)])
    result = evaluate(pred, empty_frame("annotations"))
    m, matches = result.summary, result.table
    assert (m["tp"], m["fp"], m["fn"]) == (0, 2, 0)
    assert m["precision"] == 0 / (0 + 2)
    assert m["recall"] is None  # no truth sign: recall undefined
    assert m["f1"] == 0.0
    assert m["error_mean_m"] is None
    assert m["segments_missing_truth"] == ["s"]
    json.loads(metrics_json(m))  # valid JSON, no NaN
    assert len(matches) == 2


def test_empty_signs_are_all_fn(annotations):
    truth = annotations([("a", "s", "X", 0, 0), ("b", "s", "X", 0, 50)])
    result = evaluate(empty_frame("signs"), truth)
    m, matches = result.summary, result.table
    assert (m["tp"], m["fp"], m["fn"]) == (0, 0, 2)
    assert m["precision"] is None and m["recall"] == 0.0 and m["f1"] == 0.0
    assert list(matches.outcome) == ["FN", "FN"]
    to_arrow(matches, MATCHES)


def test_nothing_at_all():
    result = evaluate(empty_frame("signs"), empty_frame("annotations"))
    m, matches = result.summary, result.table
    assert (m["tp"], m["fp"], m["fn"]) == (0, 0, 0)
    assert m["precision"] is None and m["recall"] is None and m["f1"] is None
    assert matches.empty
    to_arrow(matches, MATCHES)


@pytest.mark.parametrize("radius", [0, -1, math.nan, math.inf])
def test_bad_radius_is_a_config_error(radius):
    with pytest.raises(ConfigError, match="radius must be a positive number"):
        EvaluateConfig(radius_m=radius)


def test_bad_signs_table_is_a_schema_error(signs, annotations):
    with pytest.raises(SchemaError, match="'lat'"):
        pred = signs([(1, "s", "X", 0, 0)])
        pred.loc[0, "lat"] = np.nan
        evaluate(pred, annotations([("a", "s", "X", 0, 0)]), source="signs.parquet")


def test_metrics_json_rounds_ratios_and_metres_but_keeps_counts(signs, annotations):
    truth = annotations([("a", "s", "X", 0, 0), ("b", "s", "X", 0, 100), ("c", "s", "X", 0, 200)])
    m = evaluate(signs([(1, "s", "X", 0, 1.23456789)]), truth).summary
    data = json.loads(metrics_json(m))
    assert data["recall"] == round(1 / 3, 6)
    assert data["error_mean_m"] == round(m["error_mean_m"], 4)
    assert list(data) == sorted(data)
    assert {
        "tp",
        "fp",
        "fn",
        "precision",
        "recall",
        "f1",
        "error_mean_m",
        "error_std_m",
        "error_median_m",
        "error_p90_m",
        "per_class",
        "per_segment",
    } <= set(data)


def test_match_signs_directly_on_truth_signs(signs, annotations):
    truth = truth_signs(annotations([("a", "s", "X", 0, 0)]))
    matches = match_signs(signs([(5, "s", "X", 0, 3)]), truth, radius_m=15)
    assert matches.outcome.tolist() == ["TP"]
    assert matches.nearest_m.iloc[0] == pytest.approx(3, abs=1e-3)


def test_the_signs_of_one_post_pair_by_label_without_changing_the_counts(signs, annotations):
    """Truth: A at 0 m and B at 1 m east on one post. Predictions: 'A' at 1.2 m and 'B' at
    0.1 m. By distance alone they swap (0.2 + 0.1 = 0.3 m beats 1.2 + 0.9 = 2.1 m); a 3 m
    label cost makes the swap cost 0.3 + 2 x 3 = 6.3 m, so each pairs with its own sign."""
    truth = annotations([("a", "s", "A", 0.0, 0.0), ("b", "s", "B", 1.0, 0.0)])
    pred = signs([(1, "s", "A", 1.2, 0.0), (2, "s", "B", 0.1, 0.0)])
    by_distance = evaluate(pred, truth, EvaluateConfig(label_cost_m=0.0)).summary
    by_label = evaluate(pred, truth, EvaluateConfig(label_cost_m=3.0)).summary
    assert by_distance["tp"] == by_label["tp"] == 2 and by_distance["fp"] == by_label["fp"] == 0
    assert by_distance["label_accuracy"] == 0.0 and by_label["label_accuracy"] == 1.0
    assert by_distance["error_mean_m"] == pytest.approx((0.2 + 0.1) / 2, abs=1e-3)
    assert by_label["error_mean_m"] == pytest.approx((1.2 + 0.9) / 2, abs=1e-3)
    # a label cost never trades a pair away: one prediction 'A' reaching only B still pairs
    lone = evaluate(signs([(1, "s", "A", 1.0, 0.0)]), truth, EvaluateConfig()).summary
    assert lone["tp"] == 1
    with pytest.raises(ConfigError, match="label cost"):
        EvaluateConfig(label_cost_m=-1.0)
