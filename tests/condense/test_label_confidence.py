"""The label confidence: how sure a sign's voted label is (signhunter.condense.label_confidence)."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from signhunter.condense.label_confidence import (
    LABEL_CUES,
    LabelConfidence,
    fit_label_confidence,
    label_cues,
    load_label_confidence,
    save_label_confidence,
)
from signhunter.errors import ConfigError, ModelError


def _signs(**columns) -> pd.DataFrame:
    base = {"label_score": [1.0, 0.5], "n_detections": [1, 8], "score": [0.4, 0.6]}
    return pd.DataFrame({**base, **columns})


def test_cues_are_read_from_the_signs_table():
    cues = label_cues(_signs(max_score=[0.4, 0.9]))
    assert cues.shape == (2, len(LABEL_CUES))
    np.testing.assert_allclose(cues[1], [0.5, math.log(8), 0.9, 0.6])
    # without max_score (a table of another source) the mean score stands in
    np.testing.assert_allclose(label_cues(_signs())[:, 2], [0.4, 0.6])
    with pytest.raises(ValueError, match="the signs lack n_detections"):
        label_cues(_signs().drop(columns="n_detections"))


def test_prediction_worked_by_hand():
    model = LabelConfidence(
        mean=(0.9, 0.0, 0.5, 0.5),
        scale=(0.1, 1.0, 0.25, 0.5),
        weights=(1.0, 0.5, 2.0, 0.0),
        bias=1.0,
    )
    # share 1.0 -> z 1; log n 2 -> z 2; max 0.25 -> z -1; mean score anything (weight 0):
    # margin 1 + 1 x 1 + 0.5 x 2 + 2 x (-1) = 1
    p = model.predict(np.array([[1.0, 2.0, 0.25, 0.9]]))
    assert p[0] == pytest.approx(1 / (1 + math.exp(-1.0)))
    # a NaN cue counts as its mean: here the share, so the margin loses its +1
    p = model.predict(np.array([[np.nan, 2.0, 0.25, 0.9]]))
    assert p[0] == pytest.approx(0.5)


def test_fit_ranks_more_evidence_higher_and_is_deterministic():
    rng = np.random.default_rng(0)
    n = 400
    share = rng.uniform(0.4, 1.0, n)
    log_n = rng.uniform(0.0, 3.0, n)
    top = rng.uniform(0.1, 1.0, n)
    mean = top * rng.uniform(0.6, 1.0, n)
    cues = np.stack([share, log_n, top, mean], axis=1)
    right = rng.uniform(size=n) < 1 / (1 + np.exp(-(-4 + 3 * share + 1.0 * log_n + 2 * top)))
    a = fit_label_confidence(cues, right)
    b = fit_label_confidence(cues, right)
    assert a == b
    assert a.weights[0] > 0 and a.weights[1] > 0 and a.weights[2] > 0
    p = a.predict(cues)
    assert abs(p.mean() - right.mean()) < 0.01  # a logistic fit matches the base rate
    with pytest.raises(ValueError, match="two right and two wrong"):
        fit_label_confidence(cues[:5], np.ones(5, bool))
    with pytest.raises(ValueError, match="not finite"):
        fit_label_confidence(np.where(np.arange(n)[:, None] == 3, np.inf, cues), right)


def test_save_load_and_bad_files(tmp_path):
    model = LabelConfidence((0.9, 1.0, 0.7, 0.5), (0.1, 0.8, 0.2, 0.15), (0.5, 0.4, 0.5, 0.7), 3.0)
    path = save_label_confidence(model, tmp_path / "label.json")
    assert load_label_confidence(path) == model
    doc = json.loads(path.read_text())
    assert doc["kind"] == "label-confidence" and doc["model"]["cues"] == list(LABEL_CUES)
    for change, message in (
        (lambda d: d["model"].pop("bias"), "lacks 'bias'"),
        (lambda d: d["model"].update(scale=[0.1, 0.0, 0.2, 0.1]), "every scale must be > 0"),
        (lambda d: d["model"].update(weights=[1.0]), "weights has 1 values, expected 4"),
        (lambda d: d["model"].update(cues=["label_score"]), "expected ['label_score'"),
        (lambda d: d.update(kind="confidence"), "expected a 'label-confidence' model"),
    ):
        bad = json.loads(path.read_text())
        change(bad)
        broken = tmp_path / "broken.json"
        broken.write_text(json.dumps(bad))
        with pytest.raises(ModelError) as err:
            load_label_confidence(broken)
        assert message in str(err.value) and str(broken) in str(err.value)
        assert len(str(err.value).splitlines()) == 1
    (tmp_path / "text.json").write_text("not json")
    with pytest.raises(ModelError, match="not valid JSON"):
        load_label_confidence(tmp_path / "text.json")
    with pytest.raises(ConfigError, match="bias must be finite"):
        LabelConfidence((0.0,) * 4, (1.0,) * 4, (0.0,) * 4, float("nan"))


def test_the_shipped_model_loads_and_is_surer_of_more_evidence():
    model = load_label_confidence()
    assert "benchmarks.label_calibration" in model.provenance["command"]
    one_weak = label_cues(_signs(label_score=[1.0, 1.0], n_detections=[1, 9], score=[0.2, 0.7]))
    p = model.predict(one_weak)
    assert p[0] < p[1] and 0.0 < p[0] < 0.9 and p[1] > 0.95


def test_condense_writes_the_label_confidence(make_track):
    from signhunter.condense.config import CondenseConfig
    from signhunter.condense.inventory import add_inventory
    from signhunter.condense.stage import condense
    from signhunter.condense.stitch import stitch_tracks

    tracks = make_track([(0, 0), (0, 8), (0, 16)], (-4, 40), labels=["A", "B", "A"])
    config = CondenseConfig(sign_filter="none")
    signs = condense(tracks, config).table
    # the shipped model over the sign's own cues: its vote's share, 3 detections, their scores
    expected = load_label_confidence().predict(label_cues(signs))
    np.testing.assert_allclose(signs["label_confidence"], expected, rtol=1e-6)
    assert 0.0 < signs["label_confidence"].iloc[0] < 1.0
    # a model of zero weights and zero bias says 0.5 of every label
    even = LabelConfidence((0.0,) * 4, (1.0,) * 4, (0.0,) * 4, 0.0)
    stitched, _ = stitch_tracks(tracks, config)
    base = signs.drop(columns=["label_confidence"])
    again = add_inventory(stitched, base, config=config, label_model=even)
    assert again["label_confidence"].tolist() == [0.5]
