from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from signhunter.detect.evaluation import evaluate_detections, mean_average_precision


def _perfect(annotations: pd.DataFrame) -> pd.DataFrame:
    d = annotations.copy()
    d["detection_id"] = np.arange(len(d))
    d["score"] = 0.9
    return d


def test_the_truth_itself_scores_map_1_and_zero_gps_error(world):
    _, survey = world
    m = evaluate_detections(_perfect(survey.annotations), survey.annotations, survey.frames)
    assert m["map50"] == pytest.approx(1.0)
    assert m["n_true_detections"] == len(survey.annotations)
    assert m["gps_error"]["median_m"] == pytest.approx(0.0, abs=1e-6)
    assert set(m["per_class"]) == set(survey.annotations["label"])


def test_gps_error_is_the_haversine_distance_of_true_detections(world):
    from signhunter.geo import offset_to_position

    _, survey = world
    d = _perfect(survey.annotations)
    # every prediction 10 m north of its sign (heading 0: forward = north)
    d["lat"], d["lon"] = offset_to_position(d["lat"], d["lon"], 0.0, 10.0, 0.0)
    m = evaluate_detections(d, survey.annotations, survey.frames)
    # spherical step with R = 6378137, measured with Haversine R = 6371000
    assert m["gps_error"]["median_m"] == pytest.approx(10.0 * 6371000 / 6378137, rel=1e-6)


def test_a_confident_false_positive_and_a_miss_lower_the_ap(world):
    _, survey = world
    ann = survey.annotations
    d = _perfect(ann)
    label = ann["label"].iloc[0]
    n = int((ann["label"] == label).sum())
    # one box of that class moved off its sign (an FP and a miss), scored above the rest
    i = d.index[d["label"] == label][0]
    d.loc[i, ["x1", "x2"]] = d.loc[i, ["x1", "x2"]].to_numpy() + 500.0
    d.loc[i, "score"] = 0.99
    ap = mean_average_precision(d, ann, survey.frames)["per_class"][label]
    # precision at recall k/n is (k)/(k+1) once the FP leads; recall stops at (n-1)/n
    assert 0.5 < ap < (n - 1) / n
    others = [c for c in set(ann["label"]) if c != label]
    for c in others:
        assert mean_average_precision(d, ann, survey.frames)["per_class"][c] == pytest.approx(1.0)


def test_no_detections_scores_zero(world):
    _, survey = world
    m = evaluate_detections(
        _perfect(survey.annotations).iloc[:0], survey.annotations, survey.frames
    )
    assert m["map50"] == 0.0 and m["gps_error"]["n"] == 0


def _box_rows(rows, **extra):
    cols = ["image", "x1", "y1", "x2", "y2"]
    df = pd.DataFrame(rows, columns=cols + list(extra))
    return df.assign(segment="g", label="x")


def test_class_agnostic_ap_by_size_and_recall_precision_at_the_cut():
    from signhunter.detect.evaluation import agnostic_figures

    frames = pd.DataFrame({"segment": "g", "image": ["a", "b"]})
    truth = _box_rows(
        [
            ["a", 0, 0, 20, 20, False],  # small: 400 px < 32 x 32
            ["a", 100, 0, 140, 40, False],  # medium: never found
            ["b", 0, 0, 100, 100, False],  # large
            ["b", 200, 200, 230, 230, True],  # an ignore box (an unboxed sign)
        ],
        ignore=None,
    )
    dets = _box_rows(
        [
            ["b", 200, 200, 230, 230, 0.95],  # on the ignore box: neither true nor false
            ["a", 0, 0, 20, 20, 0.9],
            ["a", 50, 50, 70, 70, 0.8],  # a small false positive
            ["b", 0, 0, 100, 100, 0.7],
            ["b", 300, 0, 310, 10, 0.3],  # under the cut
        ],
        score=None,
    )
    f = agnostic_figures(dets, truth, frames, cut=0.5)
    # ranked: TP (recall 1/3, precision 1), FP, TP (recall 2/3, precision 2/3); the ignored
    # one drops out. 101-point interpolation: recall 0..0.33 -> 1, 0.34..0.66 -> 2/3, rest 0
    assert f["ap50"] == pytest.approx((34 * 1 + 33 * 2 / 3) / 101)
    assert f["by_size"]["small"] == {"ap50": pytest.approx(1.0), "n_truth": 1}
    assert f["by_size"]["medium"] == {"ap50": 0.0, "n_truth": 1}
    assert f["by_size"]["large"] == {"ap50": pytest.approx(1.0), "n_truth": 1}
    # kept at 0.5: four boxes, one on the ignore box -> 3 counted, 2 of them true
    assert (f["n_kept"], f["true_kept"], f["n_truth"]) == (3, 2, 3)
    assert f["recall"] == pytest.approx(2 / 3) and f["precision"] == pytest.approx(2 / 3)


def test_class_agnostic_ranking_uses_the_sign_here_score_not_the_class_factor():
    from signhunter.detect.evaluation import agnostic_figures

    frames = pd.DataFrame({"segment": "g", "image": ["a"]})
    truth = _box_rows([["a", 0, 0, 40, 40]])
    # the true box is surely a sign of a doubtful class; the false one a sure class of a
    # doubtful sign: by score (det x sign x class) the false one would rank first
    dets = _box_rows(
        [["a", 0, 0, 40, 40, 0.9, 1.0, 0.2], ["a", 100, 0, 140, 40, 0.5, 1.0, 1.0]],
        det_score=None,
        sign_score=None,
        class_score=None,
    )
    dets["score"] = dets["det_score"] * dets["sign_score"] * dets["class_score"]
    f = agnostic_figures(dets, truth, frames, cut=0.6)
    assert f["ap50"] == pytest.approx(1.0)  # the true one first: precision 1 at recall 1
    assert (f["n_kept"], f["true_kept"]) == (1, 1)  # 0.9 kept, 0.5 cut, whatever the class
