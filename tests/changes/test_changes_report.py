"""The report's changes section, from a run folder holding changes.parquet (and changes.json)."""

from __future__ import annotations

import json

from changes_tables import NEW, OLD, signs

from signhunter.changes.config import ChangesConfig
from signhunter.changes.stage import detect_changes
from signhunter.changes.years import survey_years
from signhunter.report.data import load_run
from signhunter.report.html import build_report
from signhunter.tables import write_table


def test_the_map_styles_each_change_apart(tmp_path):
    write_table(signs(NEW), tmp_path / "signs.parquet", "signs")
    result = detect_changes(signs(OLD), signs(NEW))
    result.metadata.update(old_year=2012, new_year=2013)
    result.write(tmp_path / "changes.parquet")
    scores = {"per_type": {"moved": {"predicted": 1, "right": 1, "truth": 1, "found": 1,
                                     "precision": 1.0, "recall": 1.0}}}  # fmt: skip
    (tmp_path / "changes.json").write_text(json.dumps(scores))
    page = build_report(load_run(tmp_path))
    assert "<h2>Changes since 2012</h2>" in page
    for kind in ("unchanged", "moved", "replaced", "added", "removed"):
        assert f'class="change {kind}"' in page
    assert "moved: W1-1 (old #1) -&gt; W1-1 (new #11), 20.0 m" in page
    assert 'class="changes-scores"' in page


def test_the_claims_left_out_are_drawn_and_counted(tmp_path):
    # the removed D3-1 scores 0.3, under a claim cut of 0.5: unconfirmed; the legend counts
    # it, its dot is pale orange; no sign is unsurveyed, so that key is left out of the legend
    old, new = signs(OLD), signs(NEW)
    old["confidence"] = [0.9, 0.9, 0.9, 0.3]
    write_table(new, tmp_path / "signs.parquet", "signs")
    detect_changes(old, new, ChangesConfig(min_claim_confidence=0.5)).write(
        tmp_path / "changes.parquet"
    )
    page = build_report(load_run(tmp_path))
    assert 'class="change unconfirmed"' in page and "unconfirmed (1)" in page
    assert "#fdd0a2" in page and "unsurveyed (" not in page


def test_no_changes_no_section(tmp_path):
    write_table(signs(NEW), tmp_path / "signs.parquet", "signs")
    assert "Changes since" not in build_report(load_run(tmp_path))


def test_survey_years(tmp_path):
    for name in ("2013", "2012", "truth", "notes"):
        (tmp_path / name).mkdir()
    assert survey_years([tmp_path]) == [(2012, tmp_path / "2012"), (2013, tmp_path / "2013")]
    assert survey_years([tmp_path / "2012"]) is None  # one year: the one-year run
    assert survey_years([tmp_path, tmp_path / "2012"]) is None


def test_one_map_per_road(tmp_path):
    old = signs(OLD).assign(segment=["seg_000", "seg_000", "seg_001", "seg_001"])
    new = signs(NEW).assign(segment=["seg_000", "seg_000", "seg_001", "seg_001"])
    write_table(new, tmp_path / "signs.parquet", "signs")
    detect_changes(old, new).write(tmp_path / "changes.parquet")
    page = build_report(load_run(tmp_path))
    assert page.count('<details class="changes-road"') == 2
    assert "<summary>Road seg_000 (1 unchanged, 1 moved)</summary>" in page
    assert "Changes since the last survey" in page  # no year in these tables
