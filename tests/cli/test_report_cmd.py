"""``signhunter report RUN_DIR``: writes the page (atomically), one summary line, clean errors."""

from __future__ import annotations

import pytest
from report_run import build_run
from typer.testing import CliRunner

from signhunter.cli.app import build_app


@pytest.fixture
def run(tmp_path):
    return build_run(tmp_path)


def _invoke(*args):
    return CliRunner().invoke(build_app(), ["report", *map(str, args)])


def test_default_output_is_in_the_run_folder(run):
    result = _invoke(run.path, "--frames", 2)
    assert result.exit_code == 0, result.output
    page = (run.path / "report.html").read_text(encoding="utf-8")
    assert f'<td class="tp">{run.tp}</td>' in page
    assert page.count('<figure class="frame">') == 2
    assert (
        "wrote " in result.output
        and "4 signs in 2 segment(s), TP 3 FP 1 FN 1, 2 frame(s)" in result.output
    )
    assert not list(run.path.glob(".report.html.*"))  # no temporary file left behind


def test_output_option_and_missing_files_in_the_summary(tmp_path):
    r = build_run(tmp_path, metrics=False, matches=False)
    out = tmp_path / "page.html"
    result = _invoke(r.path, "-o", out, "--title", "Route 7")
    assert result.exit_code == 0, result.output
    assert "missing: metrics.json, matches.parquet" in result.output
    assert "<h1>Route 7</h1>" in out.read_text(encoding="utf-8")
    assert not (r.path / "report.html").exists()


def test_no_signs_is_one_line_error(tmp_path):
    result = _invoke(tmp_path)
    assert result.exit_code == 1
    assert "no signs.parquet in the run folder" in result.output
    assert "Traceback" not in result.output


def test_bad_option_value(run):
    result = _invoke(run.path, "--frames", -1)
    assert result.exit_code == 2 and "n_frames must be an integer >= 0" in result.output


def test_output_folder_is_refused(run, tmp_path):
    result = _invoke(run.path, "-o", tmp_path)
    assert result.exit_code == 1 and "is a folder" in result.output
