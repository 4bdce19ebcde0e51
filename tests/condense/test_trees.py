"""Boosted trees (condense.trees) and the boosted confidence model built on them."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from signhunter.condense.confidence import (
    FEATURES,
    fit_confidence,
    load_confidence,
    save_confidence,
)
from signhunter.condense.confidence_boosted import BoostedConfidence
from signhunter.condense.trees import BoostingParams, Tree, boosted_margin, fit_boosted
from signhunter.errors import ConfigError, ModelError

ONE_SPLIT = BoostingParams(n_trees=1, learning_rate=1.0, max_leaves=2, min_leaf=1, l2=0.0)


def test_one_round_is_a_newton_step_worked_by_hand():
    x = np.array([[0.0], [1.0], [2.0], [3.0]])
    y = np.array([0, 0, 1, 1])
    base, (tree,) = fit_boosted(x, y, ONE_SPLIT)
    # mean label 0.5: base margin log(0.5 / 0.5) = 0, so p = 0.5, g = p - y, h = p (1 - p)
    assert base == 0.0
    # g = (0.5, 0.5, -0.5, -0.5), h = 0.25 each; the split between 1 and 2 (threshold 1.5):
    # left G = 1, H = 0.5 -> value -1 / 0.5 = -2; right G = -1 -> +2
    assert tree.feature.tolist() == [0, -1, -1]
    assert tree.threshold[0] == 1.5
    assert tree.value.tolist() == pytest.approx([0.0, -2.0, 2.0])
    np.testing.assert_allclose(boosted_margin(base, [tree], x), [-2.0, -2.0, 2.0, 2.0])
    # the ridge and the learning rate shrink the leaves: -lr G / (H + l2) = -0.5 * 1 / 1.5
    params = BoostingParams(n_trees=1, learning_rate=0.5, max_leaves=2, min_leaf=1, l2=1.0)
    _, (shrunk,) = fit_boosted(x, y, params)
    assert shrunk.value[1:].tolist() == pytest.approx([-0.5 / 1.5, 0.5 / 1.5])


def test_min_leaf_and_ties_decide_the_split():
    x = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])  # two equal features
    y = np.array([0, 0, 1, 1])
    _, (tree,) = fit_boosted(x, y, ONE_SPLIT)
    assert tree.feature[0] == 0  # a tie goes to the lower feature index
    # three rows a leaf at least: no split of four rows leaves that on both sides
    params = BoostingParams(n_trees=1, learning_rate=1.0, max_leaves=2, min_leaf=3, l2=0.0)
    _, (stump,) = fit_boosted(x, y, params)
    assert stump.feature.tolist() == [-1] and stump.value.tolist() == [0.0]
    # a constant feature cannot split
    _, (flat,) = fit_boosted(np.ones((4, 1)), y, ONE_SPLIT)
    assert flat.feature.tolist() == [-1]


def test_best_first_growth_stops_at_max_leaves():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(300, 3))
    y = ((x[:, 0] > 0) ^ (x[:, 1] > 0)).astype(int)  # an interaction no single cue shows
    grown = {}
    for leaves in (2, 3, 8):
        params = BoostingParams(n_trees=1, max_leaves=leaves, min_leaf=5)
        _, (tree,) = fit_boosted(x, y, params)
        grown[leaves] = int((tree.feature < 0).sum())
    # two and three leaves are reached; with room for eight, the growth stops where no split
    # gains any more, past the four quadrants of the XOR
    assert grown[2] == 2 and grown[3] == 3 and 4 <= grown[8] <= 8
    base, trees = fit_boosted(x, y, BoostingParams(n_trees=100, learning_rate=0.2, min_leaf=5))
    p = 1 / (1 + np.exp(-boosted_margin(base, trees, x)))
    assert ((p > 0.5) == y).mean() > 0.9  # the trees learn the XOR a logistic model cannot
    assert json.dumps([t.to_dict() for t in trees]) == json.dumps(
        [t.to_dict() for t in fit_boosted(x, y, BoostingParams(100, 0.2, 8, 5))[1]]
    )  # deterministic


def test_bad_trees_and_params_are_refused():
    with pytest.raises(ValueError, match="child of one earlier node"):
        Tree(
            feature=np.array([0, -1, -1]),
            threshold=np.array([0.5, 0.0, 0.0]),
            left=np.array([1, -1, -1]),
            right=np.array([1, -1, -1]),  # both children the same node
            value=np.zeros(3),
        )
    with pytest.raises(ValueError, match="value has 2 entries, expected 3"):
        Tree(np.array([0, -1, -1]), np.zeros(3), np.array([1, -1, -1]), np.array([2, -1, -1]),
             np.zeros(2))  # fmt: skip
    with pytest.raises(ValueError, match="child of one earlier node"):
        Tree(  # node 1's child is node 1 itself: not an earlier node
            feature=np.array([0, 0, -1, -1]),
            threshold=np.array([0.5, 0.2, 0.0, 0.0]),
            left=np.array([1, 1, -1, -1]),
            right=np.array([3, 2, -1, -1]),
            value=np.zeros(4),
        )
    with pytest.raises(ValueError, match="not finite"):
        Tree(np.array([0, -1, -1]), np.array([np.nan, 0, 0]), np.array([1, -1, -1]),
             np.array([2, -1, -1]), np.zeros(3))  # fmt: skip
    with pytest.raises(ValueError, match="learning_rate must be in"):
        BoostingParams(learning_rate=0.0)
    with pytest.raises(ValueError, match="n_trees must be an integer"):
        BoostingParams(n_trees=2.5)
    with pytest.raises(ValueError, match="0 or 1"):
        fit_boosted(np.array([[0.0], [1.0]]), np.array([0, 2]))
    with pytest.raises(ValueError, match="missing"):
        fit_boosted(np.array([[np.nan], [1.0]]), np.array([0, 1]))


def _signs(n=240, seed=0):
    """Signs whose truth is an interaction: a one-detection track is true only when its
    class score is high; a longer track is true unless its class score is very low."""
    rng = np.random.default_rng(seed)
    x = pd.DataFrame({name: rng.normal(size=n) for name in FEATURES})
    single = rng.random(n) < 0.5
    x["log_detections"] = np.where(single, 0.0, np.log(rng.integers(2, 9, n)))
    x["mean_class_score"] = rng.random(n)
    truth = np.where(single, x["mean_class_score"] > 0.7, x["mean_class_score"] > 0.1)
    return x, truth


def test_boosted_confidence_fits_saves_and_loads(tmp_path):
    x, truth = _signs()
    few = BoostingParams(n_trees=60, learning_rate=0.1)  # few rounds: a test never trains long
    model = fit_confidence(x, truth, int(truth.sum()), model_type="boosted", boosting=few)
    assert isinstance(model, BoostedConfidence) and model.features == tuple(FEATURES)
    p = model.predict(x)
    assert ((p >= model.threshold) == truth).mean() > 0.9
    path = save_confidence(model, tmp_path / "boosted.json")
    doc = json.loads(path.read_text())
    assert doc["model"]["type"] == "boosted" and len(doc["model"]["trees"]) == 60
    again = load_confidence(path)
    np.testing.assert_array_equal(again.predict(x), p)
    assert again.threshold == model.threshold
    # a cue not read for a sign counts as its training mean
    nan = x.iloc[:3].assign(mean_class_score=np.nan)
    mean = x.iloc[:3].assign(mean_class_score=x["mean_class_score"].mean())
    np.testing.assert_array_equal(model.predict(nan), model.predict(mean))


def test_boosted_threshold_is_chosen_out_of_sample():
    x, truth = _signs()
    few = BoostingParams(n_trees=40, learning_rate=0.1)
    model = fit_confidence(x, truth, int(truth.sum()), model_type="boosted", boosting=few)
    again = fit_confidence(x, truth, int(truth.sum()), model_type="boosted", boosting=few)
    assert again.to_dict() == model.to_dict()
    assert 0.0 < model.threshold < 1.0
    # not the cut of best F1 over the fitted signs' own (in-sample) confidences
    from signhunter.condense.confidence import best_threshold

    assert model.threshold != best_threshold(model.predict(x), truth, int(truth.sum()))
    with pytest.raises(ValueError, match="at least 10 signs"):
        fit_confidence(x.iloc[:8], truth[:8], 8, model_type="boosted")
    with pytest.raises(ConfigError, match="expected one of logistic, boosted"):
        fit_confidence(x, truth, int(truth.sum()), model_type="forest")


def test_a_bad_boosted_file_is_one_line(tmp_path):
    x, truth = _signs()
    model = fit_confidence(
        x, truth, int(truth.sum()), model_type="boosted", boosting=BoostingParams(n_trees=3)
    )
    doc = model.to_dict()
    for change, message in (
        (lambda m: m.update(type="forest"), "unknown confidence model type 'forest'"),
        (lambda m: m.pop("trees"), "lacks 'trees'"),
        (lambda m: m["trees"][0].update(value=[0.0]), "tree 0: tree: value has 1 entries"),
        (lambda m: m["trees"][2].pop("left"), "tree 2 lacks 'left'"),
        (
            lambda m: m["trees"][1].update(feature=[99] + m["trees"][1]["feature"][1:]),
            "splits on feature 99 of 12",
        ),
        (lambda m: m.update(features=["colour"]), "unknown feature 'colour'"),
        (lambda m: m.update(trees=[]), "no trees"),
    ):
        bad = json.loads(json.dumps(doc))
        change(bad["model"])
        path = tmp_path / "bad.json"
        path.write_text(json.dumps(bad))
        with pytest.raises(ModelError, match=message) as err:
            load_confidence(path)
        assert str(path) in str(err.value) and "\n" not in str(err.value)
    # the base margin is the log-odds of the true share
    share = truth.mean()
    assert model.base_margin == pytest.approx(math.log(share / (1 - share)))


def test_plateau_threshold_is_the_middle_of_the_best_cuts():
    from signhunter.condense.confidence_boosted import plateau_threshold

    p = np.array([0.9, 0.8, 0.7, 0.6, 0.3])
    is_true = np.array([True, True, False, True, False])
    # cuts 0, 0.45, 0.65, 0.75, 0.85 keep 5, 4, 3, 2, 1 signs of 3 truth signs:
    # F1 = 6/8, 6/7, 4/6, 4/5, 2/4 (2 TP / (2 TP + FP + FN))
    assert plateau_threshold(p, is_true, 3) == 0.45  # 6/7 alone within 0.002
    # 6/7 and 4/5 (0.45, 0.75): the lower of the two, itself a cut of near-best F1 (a mean of
    # two cuts apart can fall where F1 is worse)
    assert plateau_threshold(p, is_true, 3, tolerance=0.06) == 0.45
    assert plateau_threshold(p, is_true, 3, tolerance=0.4) == 0.65  # all five: the middle
