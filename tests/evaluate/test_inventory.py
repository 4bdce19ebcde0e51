"""The inventory's evaluation on a tiny hand-made truth (expected values worked by hand)."""

from __future__ import annotations

import pandas as pd
import pytest
from typer.testing import CliRunner

from signhunter.cli.app import build_app
from signhunter.evaluate.inventory import top_confusions, truth_inventory_file
from signhunter.evaluate.stage import evaluate
from signhunter.tables import write_table

# truth: s1 (label A) over s2 (B) on post 1 at the origin, s3 (C) alone 50 m east, on the left
TRUTH = [("s1", "seg", "A", 0.0, 0.0), ("s2", "seg", "B", 0.5, 0.0), ("s3", "seg", "C", 50.0, 0.0)]
# predictions: p1 1 m north of s1, p2 0.1 m east of s2, p3 3 m north of s3
PRED = [(1, "seg", "A", 0.0, 1.0), (2, "seg", "A", 0.6, 0.0), (3, "seg", "C", 50.0, 3.0)]


def _truth_inventory() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "sign_id": ["s1", "s2", "s3"],
            "segment": "seg",
            "year": 0,
            "label": ["A", "B", "C"],
            "side": ["right", "right", "left"],
            "post_id": [1, 1, 2],
            "slot": [0, 1, 0],
            "facing_deg": [180.0, 180.0, 10.0],
            "present": True,
        }
    )


def _inputs(signs, annotations, posts=(7, 7, 8)):
    ann = annotations(TRUTH)
    ann.loc[ann["sign_id"] == "s3", "side"] = "left"
    pred = signs(PRED)
    pred["side"] = ["right", "left", "left"]
    pred["facing_deg"] = [170.0, 200.0, 355.0]
    # d^2: p1 1^2 / 1 = 1 (in the 50 % ellipse, d^2 <= 1.386); p2 0.1^2 / 0.004 = 2.5 (only
    # in the 90 %, d^2 <= 4.605); p3 3^2 / 1 = 9 (in neither)
    pred["cov_ee_m2"] = [1.0, 0.004, 1.0]
    pred["cov_en_m2"] = 0.0
    pred["cov_nn_m2"] = [1.0, 0.004, 1.0]
    pred["post_id"] = list(posts)
    pred["slot"] = [0, 1, 0]
    pred["label_confidence"] = [0.9, 0.6, 0.8]  # p2's label (A for B) is the wrong one
    return pred, ann


def test_inventory_figures_of_the_true_positives(signs, annotations):
    pred, ann = _inputs(signs, annotations)
    m = evaluate(pred, ann, truth_inventory=_truth_inventory()).summary
    assert m["tp"] == 3
    assert m["label_accuracy"] == pytest.approx(2 / 3)  # p2 says A for B
    assert m["label_confusion"] == {"A": {"A": 1}, "B": {"A": 1}, "C": {"C": 1}}
    # mean (0.9 + 0.6 + 0.8) / 3; Brier ((0.9 - 1)^2 + (0.6 - 0)^2 + (0.8 - 1)^2) / 3
    assert m["label_confidence_mean"] == pytest.approx(2.3 / 3)
    assert m["label_confidence_brier"] == pytest.approx((0.01 + 0.36 + 0.04) / 3)
    assert m["per_class"]["C"]["label_confidence_brier"] == pytest.approx(0.04)
    assert m["side_accuracy"] == pytest.approx(2 / 3)  # p2 says left for right
    # facing errors 10, 20 and 15 (355 against 10, across north): median 15
    assert m["facing_error_median_deg"] == pytest.approx(15.0)
    assert m["ellipse_coverage_50"] == pytest.approx(1 / 3)
    assert m["ellipse_coverage_90"] == pytest.approx(2 / 3)
    # the one pair on a truth post (s1, s2) is on one predicted post, and no other pair is
    assert (m["post_pair_recall"], m["post_pair_precision"]) == (1.0, 1.0)
    assert m["post_grouping_accuracy"] == 1.0 and m["slot_order_accuracy"] == 1.0
    assert m["per_segment"]["seg"]["side_accuracy"] == pytest.approx(2 / 3)
    assert m["per_class"]["C"]["ellipse_coverage_90"] == 0.0


def test_wrongly_grouped_posts(signs, annotations):
    # p2 put on p3's post: the truth pair (1, 2) is split, the predicted pair (2, 3) is wrong;
    # no TP has exactly its truth post-mates
    pred, ann = _inputs(signs, annotations, posts=(7, 8, 8))
    m = evaluate(pred, ann, truth_inventory=_truth_inventory()).summary
    assert (m["post_pair_recall"], m["post_pair_precision"]) == (0.0, 0.0)
    assert m["post_grouping_accuracy"] == 0.0
    assert m["slot_order_accuracy"] is None  # no pair on one post in both


def test_without_the_inventory_columns_or_truth_the_figures_are_none(signs, annotations):
    m = evaluate(signs(PRED), annotations(TRUTH)).summary
    assert m["side_accuracy"] is None and m["ellipse_coverage_90"] is None
    assert m["label_confidence_brier"] is None
    assert m["facing_error_median_deg"] is None and m["post_grouping_accuracy"] is None


def test_confusions():
    conf = {"A": {"A": 4, "B": 2}, "B": {"A": 3}}
    assert top_confusions(conf) == [("B", "A", 3), ("A", "B", 2)]


def test_the_truth_file_is_found_from_the_world_or_a_segment(tmp_path):
    (tmp_path / "truth").mkdir()
    (tmp_path / "truth" / "signs.parquet").write_bytes(b"")
    (tmp_path / "seg_000").mkdir()
    assert truth_inventory_file(tmp_path) == tmp_path / "truth" / "signs.parquet"
    assert truth_inventory_file(tmp_path / "seg_000") == tmp_path / "truth" / "signs.parquet"
    assert truth_inventory_file(tmp_path / "truth" / "signs.parquet") is None


def test_the_command_shows_the_inventory(signs, annotations, tmp_path):
    pred, ann = _inputs(signs, annotations)
    write_table(pred, tmp_path / "signs.parquet", "signs")
    write_table(ann, tmp_path / "ann.parquet", "annotations")
    result = CliRunner().invoke(
        build_app(),
        ["evaluate", str(tmp_path / "signs.parquet"), "--truth", str(tmp_path / "ann.parquet")]
        + ["-o", str(tmp_path / "eval")],
    )
    assert result.exit_code == 0, result.output
    assert "side 0.667" in result.output and "ellipse 90 % 0.667" in result.output
    assert "B -> A 1" in result.output
    metrics = (tmp_path / "eval" / "metrics.json").read_text()
    assert '"ellipse_coverage_50": 0.333333' in metrics
