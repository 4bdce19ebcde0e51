"""run over yearly surveys: each year's run (a stand-in here: no detector), then the changes."""

from __future__ import annotations

import json

import pytest
from changes_tables import NEW, OLD, signs

import signhunter.pipeline
from signhunter.changes.years import run_years, survey_years
from signhunter.errors import InputError
from signhunter.pipeline import RunSummary
from signhunter.synth.config import SynthConfig
from signhunter.synth.generate import generate
from signhunter.tables import read_table, write_table


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    out = tmp_path_factory.mktemp("years") / "world"
    generate(SynthConfig(segments=1, frames=2, years=2, seed=5, width=320, height=180), out)
    return out


def fake_run(paths, run_dir, config=None, progress=None):
    """A stand-in for run_pipeline: the year's signs (OLD for 2012, NEW for 2013), no
    detections (so no coverage test)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    table = signs(OLD if paths[0].name == "2012" else NEW)
    write_table(table, run_dir / "signs.parquet", "signs")
    return RunSummary(run_dir=run_dir, signs=len(table))


def test_run_years_writes_changes_and_scores(world, tmp_path, monkeypatch):
    monkeypatch.setattr(signhunter.pipeline, "run_pipeline", fake_run)
    years = survey_years([world])
    assert [y for y, _ in years] == [2012, 2013]
    summary = run_years(years, tmp_path / "run")
    changes = read_table(tmp_path / "run" / "2013" / "changes.parquet", "changes")
    assert sorted(changes["change"]) == ["added", "moved", "removed", "replaced", "unchanged"]
    meta = changes.attrs["signhunter"]
    assert (meta["old_year"], meta["new_year"]) == (2012, 2013)
    assert summary.changes[(2012, 2013)].counts["moved"] == 1
    scores = json.loads((tmp_path / "run" / "2013" / "changes.json").read_text())
    assert set(scores["per_type"]) == {"unchanged", "moved", "replaced", "added", "removed"}


def test_a_year_without_frames_is_refused(tmp_path):
    for year in ("2012", "2013"):
        (tmp_path / year / "seg_000" / "JPEGImages").mkdir(parents=True)
    with pytest.raises(InputError, match="2012 survey holds no") as err:
        run_years(survey_years([tmp_path]), tmp_path / "run")
    assert "\n" not in str(err.value)
    assert not (tmp_path / "run").exists()
